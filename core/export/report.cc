#include "core/export/report.h"

#include <fmt/format.h>

#include <algorithm>
#include <limits>
#include <map>
#include <vector>

#include "core/hand/topology.h"
#include "core/kinematics/joint_type.h"

namespace handkin {
namespace {

// What Kapandji (the paper's [33], Section III-D) says of each joint kind's range.
std::string LiteratureOf(const std::string& joint, const std::string& role) {
  const std::string kind = joint.substr(0, joint.find_first_of("0123456789"));
  if (kind == "MCP" && joint != "MCP1" && role == "flexion") {
    return "flexion falls short of 90 deg for the index and increases toward the little finger; "
           "active extension up to 30-40 deg";
  }
  if (kind == "MCP" && joint != "MCP1" && role == "abduction")
    return "the index finger has the greatest side-to-side movement";
  if (kind == "PIP" && role == "flexion")
    return "flexion greater than 90 deg, increasing to 135 deg (PIP5); extension zero";
  if (kind == "DIP" && role == "flexion")
    return "flexion slightly less than 90 deg, at most 90 deg (DIP5); active extension zero or "
           "trivial";
  return "";
}

struct Limits {
  const char* name;
  double rot, trans;
};
constexpr Limits kPresets[] = {{"simple", 9, 6}, {"intermediate", 6, 3}, {"complex", 3, 2}};

double Number(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>()
                                               : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

StatusOr<nlohmann::json> ReportJson(const nlohmann::json& model, const nlohmann::json& poses) {
  if (!model.is_object() || !model.contains("joints") || !model["joints"].is_array())
    return InvalidArgumentError("model-invalid", "a model JSON has joints");
  if (!poses.is_object() || !poses.contains("poses") || !poses["poses"].is_array())
    return InvalidArgumentError("poses-invalid", "a pose document is {\"poses\": [...]}");

  nlohmann::json joints = nlohmann::json::array();
  std::map<std::string, int> dof_at;
  std::map<std::string, const nlohmann::json*> joint_of_child;  // bone -> its joint's JSON
  for (const auto& j : model["joints"]) {
    if (!j.value("fitted", false)) continue;
    const std::string name = j.value("name", "");
    joint_of_child[j.value("child", "")] = &j;
    nlohmann::json candidates = nlohmann::json::array();
    for (const auto& c : j["candidates"]) {
      candidates.push_back(
          {{"type", c["type"]},
           {"dof", c["dof"]},
           {"rot_mean_deg", c["discrepancy"]["rot_mean_deg"]},
           {"rot_max_deg", c["discrepancy"]["rot_max_deg"]},
           {"trans_mean_mm", c["discrepancy"]["trans_mean_mm"]},
           {"trans_max_mm", c["discrepancy"]["trans_max_mm"]},
           {"loocv_rot_mean_deg", c["loocv"].is_object() ? c["loocv"]["rot_mean_deg"] : nullptr},
           {"loocv_trans_mean_mm",
            c["loocv"].is_object() ? c["loocv"]["trans_mean_mm"] : nullptr}});
    }
    // Fig. 7: the simplest candidate meeting each preset's limits (else the closest).
    for (const Limits& p : kPresets) {
      int dof = -1;
      double best_excess = std::numeric_limits<double>::infinity();
      int closest = 0;
      for (const auto& c : candidates) {
        const double rot = c["rot_mean_deg"].get<double>(),
                     trans = c["trans_mean_mm"].get<double>();
        if (rot <= p.rot && trans <= p.trans) {
          dof = c["dof"].get<int>();
          break;
        }
        const double excess = std::max(rot / p.rot, trans / p.trans);
        if (excess < best_excess) {
          best_excess = excess;
          closest = c["dof"].get<int>();
        }
      }
      dof_at[p.name] += dof >= 0 ? dof : closest;
    }
    nlohmann::json ranges = nlohmann::json::array();
    for (const auto& c : j["coordinates"]) {
      ranges.push_back({{"coordinate", c["name"]},
                        {"role", c["role"]},
                        {"min_deg", c["range_deg"][0]},
                        {"max_deg", c["range_deg"][1]},
                        {"literature", LiteratureOf(name, c.value("role", ""))}});
    }
    joints.push_back(
        {{"name", name},
         {"type", j["type"]},
         {"dof", j["dof"]},
         {"pinned", j.value("pinned", false)},
         {"meets_limits", j.value("meets_limits", false)},
         {"axes", j["axes"]},
         {"rot_mean_deg", j["discrepancy"]["rot_mean_deg"]},
         {"rot_max_deg", j["discrepancy"]["rot_max_deg"]},
         {"trans_mean_mm", j["discrepancy"]["trans_mean_mm"]},
         {"trans_max_mm", j["discrepancy"]["trans_max_mm"]},
         {"loocv_rot_mean_deg", j["loocv"].is_object() ? j["loocv"]["rot_mean_deg"] : nullptr},
         {"loocv_trans_mean_mm", j["loocv"].is_object() ? j["loocv"]["trans_mean_mm"] : nullptr},
         {"candidates", candidates},
         {"ranges", ranges}});
  }
  nlohmann::json presets = nlohmann::json::array();
  for (const Limits& p : kPresets) {
    presets.push_back({{"preset", p.name},
                       {"rot_limit_deg", p.rot},
                       {"trans_limit_mm", p.trans},
                       {"dof", dof_at[p.name]}});
  }

  nlohmann::json postures = nlohmann::json::array();
  std::map<std::string, std::vector<std::pair<double, double>>> sigmas;  // bone -> (r, t)
  for (const auto& p : poses["poses"]) {
    const std::string bone = p.value("bone", ""), posture = p.value("posture", "");
    const double sr = Number(p, "sigma_r_deg"), st = Number(p, "sigma_t_mm");
    if (p.value("status", "ok") != "discarded") sigmas[bone].push_back({sr, st});
    nlohmann::json row = {{"posture", posture},
                          {"bone", bone},
                          {"sigma_r_deg", sr},
                          {"sigma_t_mm", st},
                          {"status", p.value("status", "ok")},
                          {"flags", p.contains("flags") ? p["flags"] : nlohmann::json::array()},
                          {"notes", p.contains("notes") ? p["notes"] : nlohmann::json::array()},
                          {"review_priority", p.value("review_priority", 0)},
                          {"path", p.value("path", "clusters")},
                          {"joint", nullptr},
                          {"model_rot_deg", nullptr},
                          {"model_trans_mm", nullptr}};
    if (const auto it = joint_of_child.find(bone); it != joint_of_child.end()) {
      const nlohmann::json& j = *it->second;
      row["joint"] = j["name"];
      if (j.contains("posture_errors") && j["posture_errors"].contains(posture)) {
        row["model_rot_deg"] = j["posture_errors"][posture]["rot_deg"];
        row["model_trans_mm"] = j["posture_errors"][posture]["trans_mm"];
      }
    }
    postures.push_back(std::move(row));
  }

  nlohmann::json table = nlohmann::json::array();
  std::vector<std::pair<double, double>> all;
  auto stats = [](const std::string& name, const std::vector<std::pair<double, double>>& v) {
    double rmin = INFINITY, rmax = -INFINITY, rsum = 0, tmin = INFINITY, tmax = -INFINITY, tsum = 0;
    for (const auto& [r, t] : v) {
      rmin = std::min(rmin, r), rmax = std::max(rmax, r), rsum += r;
      tmin = std::min(tmin, t), tmax = std::max(tmax, t), tsum += t;
    }
    const double n = static_cast<double>(v.size());
    return nlohmann::json{{"bone", name},
                          {"n", v.size()},
                          {"sigma_r_min_deg", rmin},
                          {"sigma_r_max_deg", rmax},
                          {"sigma_r_mean_deg", rsum / n},
                          {"sigma_t_min_mm", tmin},
                          {"sigma_t_max_mm", tmax},
                          {"sigma_t_mean_mm", tsum / n}};
  };
  for (const BoneInfo& b : AllBones()) {
    const auto it = sigmas.find(std::string(b.name));
    if (it == sigmas.end() || it->second.empty()) continue;
    table.push_back(stats(std::string(b.name), it->second));
    all.insert(all.end(), it->second.begin(), it->second.end());
  }
  if (!all.empty()) table.push_back(stats("all", all));

  return nlohmann::json{{"model", model.value("id", nlohmann::json(nullptr))},
                        {"hand", model.value("hand", nlohmann::json(nullptr))},
                        {"dof", model.value("dof", 0)},
                        {"limits", model.value("limits", nlohmann::json::object())},
                        {"joints", joints},
                        {"presets", presets},
                        {"postures", postures},
                        {"repeatability", table}};
}

namespace {

std::string CsvField(const nlohmann::json& v) {
  std::string s = v.is_string() ? v.get<std::string>() : v.is_null() ? "" : v.dump();
  if (s.find_first_of(",\"\n") != std::string::npos) {
    std::string quoted = "\"";
    for (char c : s) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
    return quoted + "\"";
  }
  return s;
}

void Rows(std::string& out, const std::string& section, const std::string& name,
          const std::string& posture, const nlohmann::json& object,
          std::initializer_list<const char*> skip = {}) {
  for (const auto& [field, value] : object.items()) {
    if (std::find_if(skip.begin(), skip.end(), [&](const char* s) { return field == s; }) !=
        skip.end())
      continue;
    if (value.is_object() || value.is_array()) continue;
    out += fmt::format("{},{},{},{},{}\n", section, CsvField(name), CsvField(posture),
                       CsvField(field), CsvField(value));
  }
}

}  // namespace

std::string ReportCsv(const nlohmann::json& report) {
  std::string out = "section,name,posture,field,value\n";
  for (const auto& j : report["joints"]) {
    const std::string name = j["name"];
    Rows(out, "joint", name, "", j, {"name"});
    for (const auto& c : j["candidates"]) {
      Rows(out, "candidate", name + " " + c["type"].get<std::string>(), "", c, {"type"});
    }
    for (const auto& r : j["ranges"]) Rows(out, "range", r["coordinate"], "", r, {"coordinate"});
  }
  for (const auto& p : report["presets"]) Rows(out, "preset", p["preset"], "", p, {"preset"});
  for (const auto& p : report["postures"])
    Rows(out, "pose", p["bone"], p["posture"], p, {"bone", "posture"});
  for (const auto& r : report["repeatability"])
    Rows(out, "repeatability", r["bone"], "", r, {"bone"});
  return out;
}

}  // namespace handkin
