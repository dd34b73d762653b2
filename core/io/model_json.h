// docs/design.md's model JSON: what `GET /v1/models/{model}` returns and `handkin fit --json`
// prints. Angles in degrees, positions in mm, axes in the scanner frame of the reference
// posture (eqs. 9-15) and, under "in_parent", in the parent bone's frame: origin at the
// parent's centroid, x radial, y distal, z = x cross y (palmar for a right hand, dorsal for
// a left one), from the hand frame the fit estimated ("frame").
#pragma once

#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "core/fitting/chain_fit.h"
#include "core/fitting/hand_fit.h"
#include "core/util/status.h"

namespace handkin {

struct ModelJsonOptions {
  std::string_view id;    // empty: null
  std::string_view hand;  // empty: null
  const std::vector<FingerChainFit>* chains = nullptr;
  std::string_view reference_posture;  // the poses' reference (the .osim meshes'); empty: left out
};

nlohmann::json ModelJson(const HandFit& fit, const PoseSet& poses, const ModelJsonOptions& options);

// A fit request as the API takes it: {"preset": "simple"|"intermediate"|"complex"} or
// {"rot_limit_deg", "trans_limit_mm"} (default: intermediate), and {"joint_types": {"MCP3":
// "2oia"}} pins. kInvalidArgument ("fit-options-invalid", "preset-unknown") for anything
// else. `normalized`, if given, receives the request as stored with its job (preset made
// explicit), which this function reads back to the same options.
StatusOr<HandFitOptions> FitOptionsFromJson(const nlohmann::json& request,
                                            nlohmann::json* normalized = nullptr);

// A model JSON read back for forward kinematics: every joint's axes (unfitted joints: a
// hinge that does not move), its coordinates by name, the bones' centroids.
struct ModelKinematics {
  std::array<JointAxes, kJointCount> axes;
  std::array<bool, kJointCount> fitted{};
  std::map<std::string, std::pair<Joint, int>> coordinates;  // "MCP2_flexion" -> joint, index
  // Per joint, its coordinates in order, with their roles and ranges of motion.
  std::array<std::vector<Coordinate>, kJointCount> joint_coordinates;
  std::array<Eigen::Vector3d, kBoneCount> centroids{};
  std::array<bool, kBoneCount> has_centroid{};
  HandFrame frame;  // the model's "frame" (default axes when absent)
};
StatusOr<ModelKinematics> ModelKinematicsFromJson(const nlohmann::json& model);

// POST /v1/models/{model}/pose: {"coordinates": {"MCP2_flexion": 30, ...}} (degrees; missing
// ones 0, MC2 fixed) -> {"poses": [the pose of every bone the model has a centroid of,
// docs/design.md's shape]}.
StatusOr<nlohmann::json> ModelPoseJson(const ModelKinematics& model, const nlohmann::json& request);

}  // namespace handkin
