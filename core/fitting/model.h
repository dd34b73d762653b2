// A fitted hand model as a record: what a fit produced, in the units of docs/design.md's model
// document (degrees, millimetres, the scanner frame of the reference posture), decoded once
// from a stored document (core/io/model_json.h, `ModelFromJson`) or made from a fit
// (`ModelOf`), and read by everything that uses a model - the report (core/export/report.h),
// the comparison of two sources (core/mocap/comparison.h), forward kinematics and the OpenSim
// export (`KinematicsOf`). It is a description: nothing here computes a fit.
//
//   Model model = ModelOf(fit, poses, {.id = job, .hand = hand, .chains = &chains});
//   nlohmann::json document = ModelJson(model);          // core/io/model_json.h
//   StatusOr<Model> back = ModelFromJson(document);      // the same record
//   ModelKinematics k = KinematicsOf(*back);             // for ForwardKinematics
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/fitting/chain_fit.h"
#include "core/fitting/hand_fit.h"
#include "core/fitting/pose_set.h"

namespace handkin {

// One candidate type of a joint as the selection saw it.
struct ModelCandidate {
  JointType type = JointType::k1a;
  bool meets_limits = false;
  Discrepancy discrepancy;
  std::optional<Discrepancy> loocv;
  bool converged = false;
  int left_out = 0;           // postures its outlier test left out (joint_fit.h)
  std::optional<double> bic;  // type_selection.h's information criterion
};

struct PostureError {
  double rot_deg = 0;
  double trans_mm = 0;
};

struct ModelJoint {
  Joint joint = Joint::kMCP2;
  bool fitted = false;  // false: too few postures; nothing below is set
  bool pinned = false;
  bool meets_limits = false;
  JointAxes axes;  // the selected type (axes.type), scanner frame, mm; directions as stored
  std::vector<Coordinate> coordinates;                    // one per DoF of the type
  std::map<std::string, std::vector<double>> angles_deg;  // per posture, per coordinate
  std::map<std::string, PostureError> posture_errors;     // per posture
  Discrepancy discrepancy;
  std::optional<Discrepancy> loocv;
  std::vector<AxisUncertainty> uncertainty;       // one per axis, or none computed
  std::vector<LeftOutPosture> left_out;           // postures the selected type's fit left out
  std::vector<JointType> indistinguishable_from;  // simpler types the data does not rule out
  std::vector<ModelCandidate> candidates;         // every type fitted, in JointType order

  JointType type() const { return axes.type; }
};

// A finger fitted as one chain (Section II-F): its residuals per bone and posture.
struct ModelChainPosture {
  std::string posture;
  std::map<std::string, std::vector<double>> angles_deg;  // per joint of the chain
  std::vector<BoneResidual> residuals;                    // per bone of the chain
};

struct ModelChain {
  int finger = 2;
  std::vector<Bone> bones;  // metacarpal first
  double rot_mean_deg = 0;
  double trans_mean_mm = 0;
  std::vector<ModelChainPosture> postures;
};

struct Model {
  Model();  // every joint named, none fitted

  std::optional<std::string> id;    // the fit job's; none from the command line
  std::optional<std::string> hand;  // the fitted hand's; none from the command line
  ModelLimits limits;
  Selection selection = Selection::kLimits;
  int dof = 0;                        // of the fitted joints' selected types
  std::vector<std::string> postures;  // of the fitted pose set
  HandFrame frame;
  std::array<ModelJoint, kJointCount> joints;                        // in Joint order
  std::array<std::optional<Eigen::Vector3d>, kBoneCount> centroids;  // mm, reference posture
  std::optional<std::string> reference_posture;  // the poses' reference (the .osim meshes')
  std::optional<std::string> source;             // "mri" or "mocap", as the service fitted it
  std::optional<std::vector<ModelChain>> chains;

  const ModelJoint& joint(Joint j) const { return joints[Index(j)]; }
  // The joint's axes in its parent bone's frame: origin at the parent's centroid, x radial,
  // y distal, z = x cross y (palmar for a right hand, dorsal for a left one), from `frame`.
  std::vector<JointAxis> AxesInParent(Joint j) const;
};

struct ModelOptions {
  std::optional<std::string> id;
  std::optional<std::string> hand;
  const std::vector<FingerChainFit>* chains = nullptr;  // none: the model has no chains
  std::optional<std::string> reference_posture;
  std::optional<std::string> source;
};

// The record of a fit of `poses` (its centroids are the model's bones').
Model ModelOf(const HandFit& fit, const PoseSet& poses, const ModelOptions& options);

// A model read for forward kinematics: every joint's axes (directions unit; unfitted joints: a
// hinge that does not move), its coordinates by name, the bones' centroids.
struct ModelKinematics {
  std::array<JointAxes, kJointCount> axes;
  std::array<bool, kJointCount> fitted{};
  std::array<std::vector<AxisUncertainty>, kJointCount> uncertainty;  // per axis, if computed
  std::array<std::vector<LeftOutPosture>, kJointCount> left_out;      // by the outlier test
  std::map<std::string, std::pair<Joint, int>> coordinates;  // "MCP2_flexion" -> joint, index
  // Per joint, its coordinates in order, with their roles and ranges of motion.
  std::array<std::vector<Coordinate>, kJointCount> joint_coordinates;
  std::array<Eigen::Vector3d, kBoneCount> centroids{};
  std::array<bool, kBoneCount> has_centroid{};
  HandFrame frame;
};
ModelKinematics KinematicsOf(const Model& model);

}  // namespace handkin
