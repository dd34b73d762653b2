#include "api/json/report_json.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/geometry/rotation.h"
#include "core/io/model_json.h"

namespace handkin {
namespace {

// NaN and infinities (an empty sample's mean) are null in a document.
nlohmann::json Number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

template <typename T>
nlohmann::json OrNull(const std::optional<T>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

// The discrepancy members a joint and each of its candidates share in the report.
void AddDiscrepancy(nlohmann::json& j, const Discrepancy& d,
                    const std::optional<Discrepancy>& loocv) {
  j["rot_mean_deg"] = d.rot_mean_deg;
  j["rot_max_deg"] = d.rot_max_deg;
  j["trans_mean_mm"] = d.trans_mean_mm;
  j["trans_max_mm"] = d.trans_max_mm;
  j["loocv_rot_mean_deg"] = loocv ? nlohmann::json(loocv->rot_mean_deg) : nlohmann::json(nullptr);
  j["loocv_trans_mean_mm"] = loocv ? nlohmann::json(loocv->trans_mean_mm) : nlohmann::json(nullptr);
}

nlohmann::json JointJson(const Report& report, const ReportJoint& row) {
  const ModelJoint& m = report.model.joint(row.joint);
  nlohmann::json candidates = nlohmann::json::array(), ranges = nlohmann::json::array();
  for (const ModelCandidate& c : m.candidates) {
    nlohmann::json candidate = {{"type", std::string(NameOf(c.type))}, {"dof", InfoOf(c.type).dof}};
    AddDiscrepancy(candidate, c.discrepancy, c.loocv);
    candidate["bic"] = c.bic ? nlohmann::json(*c.bic) : nlohmann::json(nullptr);
    candidates.push_back(std::move(candidate));
  }
  for (const ReportRange& r : row.ranges) {
    ranges.push_back({{"coordinate", r.coordinate},
                      {"role", std::string(NameOf(r.role))},
                      {"min_deg", r.min_deg},
                      {"max_deg", r.max_deg},
                      {"literature", r.literature}});
  }
  nlohmann::json j = {{"name", std::string(NameOf(row.joint))},
                      {"type", std::string(NameOf(m.type()))},
                      {"dof", InfoOf(m.type()).dof},
                      {"pinned", m.pinned},
                      {"meets_limits", m.meets_limits},
                      {"axes", AxesJson(m.axes.axes, row.axes_in_parent, m.uncertainty)},
                      {"candidates", std::move(candidates)},
                      {"ranges", std::move(ranges)},
                      {"left_out", LeftOutJson(m.left_out)},
                      {"indistinguishable_from", JointTypesJson(m.indistinguishable_from)}};
  AddDiscrepancy(j, m.discrepancy, m.loocv);
  return j;
}

nlohmann::json PoseRowJson(const Report& report, const ReportPose& row) {
  const PoseRecord& p = report.poses[row.pose];
  return {{"posture", p.posture},
          {"bone", std::string(NameOf(p.bone))},
          {"sigma_r_deg", p.sigma_r_deg},
          {"sigma_t_mm", p.sigma_t},
          {"status", std::string(NameOf(p.status))},
          {"flags", p.flags},
          {"notes", p.notes},
          {"review_priority", p.review_priority},
          {"path", p.path},
          {"joint", row.joint ? nlohmann::json(NameOf(*row.joint)) : nlohmann::json(nullptr)},
          {"model_rot_deg", row.model ? nlohmann::json(row.model->rot_deg) : nlohmann::json()},
          {"model_trans_mm", row.model ? nlohmann::json(row.model->trans_mm) : nlohmann::json()}};
}

nlohmann::json RepeatabilityJson(const Repeatability& r) {
  return {{"bone", r.bone},
          {"n", r.n},
          {"sigma_r_min_deg", r.sigma_r_min_deg},
          {"sigma_r_max_deg", r.sigma_r_max_deg},
          {"sigma_r_mean_deg", r.sigma_r_mean_deg},
          {"sigma_t_min_mm", r.sigma_t_min_mm},
          {"sigma_t_max_mm", r.sigma_t_max_mm},
          {"sigma_t_mean_mm", r.sigma_t_mean_mm}};
}

nlohmann::json SummaryJson(const SampleSummary& s) {
  return {{"mean", Number(s.mean)}, {"sd", Number(s.sd)}, {"n", s.n}};
}

nlohmann::json SideJson(const JointResiduals& s) {
  return {{"rot_mean_deg", Number(s.rot_mean_deg)},
          {"trans_mean_mm", Number(s.trans_mean_mm)},
          {"n", s.n}};
}

std::string CsvField(const nlohmann::json& v) {
  std::string s = v.is_string() ? v.get<std::string>() : v.is_null() ? "" : v.dump();
  if (s.find_first_of(",\"\n") != std::string::npos) {
    std::string quoted = "\"";
    for (char c : s) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
    return quoted + "\"";
  }
  return s;
}

// One row per scalar member of `object` (lists and objects have rows of their own).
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

nlohmann::json ReportJson(const Report& r) {
  nlohmann::json joints = nlohmann::json::array(), presets = nlohmann::json::array(),
                 postures = nlohmann::json::array(), table = nlohmann::json::array();
  for (const ReportJoint& j : r.joints) joints.push_back(JointJson(r, j));
  for (const ReportPreset& p : r.presets) {
    presets.push_back({{"preset", p.name},
                       {"rot_limit_deg", p.limits.rot_deg},
                       {"trans_limit_mm", p.limits.trans_mm},
                       {"dof", p.dof}});
  }
  for (const ReportPose& p : r.postures) postures.push_back(PoseRowJson(r, p));
  for (const Repeatability& t : r.repeatability) table.push_back(RepeatabilityJson(t));
  nlohmann::json out = {
      {"model", OrNull(r.model.id)},
      {"hand", OrNull(r.model.hand)},
      {"dof", r.model.dof},
      {"limits", {{"rot_deg", r.model.limits.rot_deg}, {"trans_mm", r.model.limits.trans_mm}}},
      {"selection", std::string(NameOf(r.model.selection))},
      {"joints", std::move(joints)},
      {"presets", std::move(presets)},
      {"postures", std::move(postures)},
      {"repeatability", std::move(table)}};
  if (r.comparison) out["comparison"] = ComparisonJson(*r.comparison);
  return out;
}

std::string ReportCsv(const Report& report) {
  const nlohmann::json r = ReportJson(report);
  std::string out = "section,name,posture,field,value\n";
  for (const auto& j : r["joints"]) {
    const std::string name = j["name"];
    Rows(out, "joint", name, "", j, {"name"});
    for (const auto& c : j["candidates"])
      Rows(out, "candidate", name + " " + c["type"].get<std::string>(), "", c, {"type"});
    for (const auto& g : j["ranges"]) Rows(out, "range", g["coordinate"], "", g, {"coordinate"});
    for (size_t k = 0; k < j["axes"].size(); ++k) {
      const nlohmann::json& u = j["axes"][k]["uncertainty"];
      if (u.is_object()) Rows(out, "axis", fmt::format("{} axis {}", name, k + 1), "", u);
    }
    for (const auto& p : j["left_out"])
      Rows(out, "left_out", name, p["posture"].get<std::string>(), p, {"posture"});
  }
  for (const auto& p : r["presets"]) Rows(out, "preset", p["preset"], "", p, {"preset"});
  for (const auto& p : r["postures"])
    Rows(out, "pose", p["bone"], p["posture"], p, {"bone", "posture"});
  for (const auto& t : r["repeatability"]) Rows(out, "repeatability", t["bone"], "", t, {"bone"});
  return out;
}

nlohmann::json ComparisonJson(const Comparison& c) {
  nlohmann::json comparisons = nlohmann::json::array(), joints = nlohmann::json::array();
  for (const SourceComparison& s : c.comparisons) {
    comparisons.push_back(
        {{"residuals", s.residuals},
         {"quantity", s.quantity},
         {"unit", s.unit},
         {"mri", SummaryJson(s.mri)},
         {"mocap", SummaryJson(s.mocap)},
         {"t", s.test ? Number(s.test->t) : nlohmann::json()},
         {"df", s.test ? Number(s.test->df) : nlohmann::json()},
         {"p", s.test ? Number(s.test->p) : nlohmann::json()},
         {"significant", s.test ? nlohmann::json(s.significant) : nlohmann::json()}});
  }
  for (const JointComparison& j : c.joints) {
    joints.push_back({{"joint", std::string(NameOf(j.joint))},
                      {"mri", SideJson(j.mri)},
                      {"mocap", SideJson(j.mocap)}});
  }
  return {{"mri_model", OrNull(c.mri_model)},
          {"mocap_model", OrNull(c.mocap_model)},
          {"alpha", c.alpha},
          {"test", Comparison::kTest},
          {"comparisons", std::move(comparisons)},
          {"joints", std::move(joints)}};
}

}  // namespace handkin
