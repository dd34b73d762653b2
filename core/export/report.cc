#include "core/export/report.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

#include "core/geometry/rotation.h"
#include "core/hand/topology.h"

namespace handkin {
namespace {

// What Kapandji (the paper's [33], Section III-D) says of each joint kind's range.
std::string LiteratureOf(Joint joint, MotionRole role) {
  const std::string name(NameOf(joint));
  const std::string kind = name.substr(0, name.find_first_of("0123456789"));
  if (kind == "MCP" && joint != Joint::kMCP1 && role == MotionRole::kFlexion) {
    return "flexion falls short of 90 deg for the index and increases toward the little finger; "
           "active extension up to 30-40 deg";
  }
  if (kind == "MCP" && joint != Joint::kMCP1 && role == MotionRole::kAbduction)
    return "the index finger has the greatest side-to-side movement";
  if (kind == "PIP" && role == MotionRole::kFlexion)
    return "flexion greater than 90 deg, increasing to 135 deg (PIP5); extension zero";
  if (kind == "DIP" && role == MotionRole::kFlexion)
    return "flexion slightly less than 90 deg, at most 90 deg (DIP5); active extension zero or "
           "trivial";
  return "";
}

struct Preset {
  const char* name;
  ModelLimits limits;
};
constexpr Preset kPresets[] = {{"simple", {9, 6}}, {"intermediate", {6, 3}}, {"complex", {3, 2}}};

// Fig. 7: the DoF of the simplest candidate meeting the limits (else of the closest one).
int DofAt(const ModelJoint& j, const ModelLimits& limits) {
  double best_excess = std::numeric_limits<double>::infinity();
  int closest = 0;
  for (const ModelCandidate& c : j.candidates) {
    const double rot = c.discrepancy.rot_mean_deg, trans = c.discrepancy.trans_mean_mm;
    if (rot <= limits.rot_deg && trans <= limits.trans_mm) return InfoOf(c.type).dof;
    const double excess = std::max(rot / limits.rot_deg, trans / limits.trans_mm);
    if (excess < best_excess) {
      best_excess = excess;
      closest = InfoOf(c.type).dof;
    }
  }
  return closest;
}

ReportJoint JointRow(const Model& model, const ModelJoint& j) {
  ReportJoint row{j.joint, model.AxesInParent(j.joint), {}};
  for (const Coordinate& c : j.coordinates) {
    row.ranges.push_back(
        {c.name, c.role, c.range_deg[0], c.range_deg[1], LiteratureOf(j.joint, c.role)});
  }
  return row;
}

Repeatability Stats(std::string name, const std::vector<std::pair<double, double>>& v) {
  Repeatability r{std::move(name), v.size(), INFINITY, -INFINITY, 0, INFINITY, -INFINITY, 0};
  for (const auto& [sr, st] : v) {
    r.sigma_r_min_deg = std::min(r.sigma_r_min_deg, sr);
    r.sigma_r_max_deg = std::max(r.sigma_r_max_deg, sr);
    r.sigma_r_mean_deg += sr;
    r.sigma_t_min_mm = std::min(r.sigma_t_min_mm, st);
    r.sigma_t_max_mm = std::max(r.sigma_t_max_mm, st);
    r.sigma_t_mean_mm += st;
  }
  r.sigma_r_mean_deg /= static_cast<double>(v.size());
  r.sigma_t_mean_mm /= static_cast<double>(v.size());
  return r;
}

}  // namespace

Report BuildReport(Model model, std::vector<PoseRecord> poses) {
  Report r;
  r.model = std::move(model);
  r.poses = std::move(poses);
  std::map<Bone, Joint> joint_of_child;
  for (const ModelJoint& j : r.model.joints) {
    if (!j.fitted) continue;
    joint_of_child[InfoOf(j.joint).child] = j.joint;
    r.joints.push_back(JointRow(r.model, j));
  }
  for (const Preset& p : kPresets) {
    ReportPreset row{p.name, p.limits, 0};
    for (const ReportJoint& j : r.joints) row.dof += DofAt(r.model.joint(j.joint), p.limits);
    r.presets.push_back(row);
  }

  std::map<Bone, std::vector<std::pair<double, double>>> sigmas;  // (r deg, t mm)
  for (size_t i = 0; i < r.poses.size(); ++i) {
    const PoseRecord& p = r.poses[i];
    if (p.status != PoseStatus::kDiscarded) sigmas[p.bone].push_back({p.sigma_r_deg, p.sigma_t});
    ReportPose row{i, std::nullopt, std::nullopt};
    if (const auto it = joint_of_child.find(p.bone); it != joint_of_child.end()) {
      row.joint = it->second;
      const auto& errors = r.model.joint(it->second).posture_errors;
      if (const auto e = errors.find(p.posture); e != errors.end()) row.model = e->second;
    }
    r.postures.push_back(row);
  }

  std::vector<std::pair<double, double>> all;
  for (const auto& [bone, v] : sigmas) {  // Bone order
    if (v.empty()) continue;
    r.repeatability.push_back(Stats(std::string(NameOf(bone)), v));
    all.insert(all.end(), v.begin(), v.end());
  }
  if (!all.empty()) r.repeatability.push_back(Stats("all", all));
  return r;
}

const char* PresetNameOf(const ModelLimits& limits) {
  for (const Preset& p : kPresets)
    if (p.limits.rot_deg == limits.rot_deg && p.limits.trans_mm == limits.trans_mm) return p.name;
  return nullptr;
}

}  // namespace handkin
