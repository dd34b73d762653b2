// The discrepancy report (issue 6): what a model says about each joint and what the poses it
// was fitted to say about registration, for the report page (report_html.h), its JSON and its
// CSV (api/json/report_json.h) - built from the model's record and the hand's pose records,
// so any stored model can be reported.
//
//   joints         per fitted joint: selected type, DoF, axes, weighted mean/max discrepancies
//                  and LOOCV of every candidate type, ranges of motion per coordinate beside
//                  what the literature the paper cites says (Section III-D)
//   presets        the model's DoF at each preset (Fig. 7's table), from the candidates
//   postures       per posture and bone: measured vs modelled discrepancy of the bone's joint,
//                  sigma_r, sigma_t, status and flags
//   repeatability  Table I: sigma_r and sigma_t min/max/mean per bone and over all bones
//   figure_svg     the hand with its joint axes, like Fig. 9 (filled in by the caller)
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/fitting/model.h"
#include "core/mocap/comparison.h"
#include "core/registration/pose_record.h"

namespace handkin {

struct ReportRange {
  std::string coordinate;  // "MCP2_flexion"
  MotionRole role = MotionRole::kFlexion;
  double min_deg = 0, max_deg = 0;
  std::string literature;  // what Kapandji says of this joint kind's range; may be empty
};

struct ReportJoint {
  Joint joint = Joint::kMCP2;  // Report::model.joint(joint) is its model
  std::vector<JointAxis> axes_in_parent;
  std::vector<ReportRange> ranges;
};

struct ReportPreset {
  const char* name = "";
  ModelLimits limits;
  int dof = 0;  // the simplest candidate meeting the limits per joint (else the closest)
};

struct ReportPose {
  size_t pose = 0;                    // Report::poses[pose]
  std::optional<Joint> joint;         // the joint the bone is the child of, if fitted
  std::optional<PostureError> model;  // that joint's modelled discrepancy in the posture
};

struct Repeatability {
  std::string bone;  // a bone's name, or "all"
  size_t n = 0;      // poses not discarded
  double sigma_r_min_deg = 0, sigma_r_max_deg = 0, sigma_r_mean_deg = 0;
  double sigma_t_min_mm = 0, sigma_t_max_mm = 0, sigma_t_mean_mm = 0;
};

// Holds the model and poses it reports; its rows refer to them.
struct Report {
  Model model;
  std::vector<PoseRecord> poses;
  std::vector<ReportJoint> joints;  // fitted joints, in Joint order
  std::vector<ReportPreset> presets;
  std::vector<ReportPose> postures;  // one per pose, in the order given
  std::vector<Repeatability> repeatability;
  std::optional<Comparison> comparison;  // MRI against motion capture, when asked for
  std::string hand_name;                 // as the lab named the hand; may be empty
  // The hand with its axes (core/export/hand_figure.h), made from the reference posture's
  // label map by whoever has it; empty when it is not at hand (a MoCap model, a deleted map).
  std::string figure_svg;
};

// The preset whose limits these are ("intermediate"), or nullptr.
const char* PresetNameOf(const ModelLimits& limits);

Report BuildReport(Model model, std::vector<PoseRecord> poses);

}  // namespace handkin
