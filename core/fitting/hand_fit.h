// The whole hand: every joint fitted with every joint type (joint_fit.h), axes given roles and
// signs (axis_conventions.h), and one type selected per joint - the simplest that meets the
// accuracy limits (Section III-A), unless the joint's type is pinned.
//
//   HandFitOptions options = HandFitOptions::Preset("intermediate").value();
//   options.pinned[Index(Joint::kMCP3)] = JointType::k2oia;
//   StatusOr<HandFit> fit = FitHand(poses, options, parallel, progress);
//
// Limits apply to the weighted-mean discrepancies of a joint over its postures - all of them
// but those its outlier test left out (joint_fit.h) - (the paper's
// complex model has a 3 degree limit and a 17.2 degree worst posture). When no type meets
// them, the one closest to them (the least max(rot / rot_limit, trans / trans_limit)) is
// selected and the joint is marked as not meeting them.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/fitting/axis_uncertainty.h"
#include "core/fitting/joint_fit.h"
#include "core/fitting/joint_observations.h"
#include "core/fitting/pose_set.h"
#include "core/fitting/type_selection.h"
#include "core/hand/hand_frame.h"
#include "core/kinematics/forward_kinematics.h"
#include "core/kinematics/motion_role.h"
#include "core/util/parallel.h"
#include "core/util/progress.h"
#include "core/util/status.h"

namespace handkin {

struct HandFitOptions {
  ModelLimits limits;
  // How each joint's type is chosen (type_selection.h): the limits, as the paper does, or by
  // cross-validation or an information criterion (the limits then only say whether it meets
  // them).
  Selection selection = Selection::kLimits;
  std::array<std::optional<JointType>, kJointCount> pinned;
  JointFitOptions joint;
  WeightOptions weights;
  // Postures a joint needs to be fitted at all (fewer: the joint is left out of the model).
  int min_postures = 3;
  // Joints left out of the model whatever the data (the MoCap set's IMC3 and IMC5).
  std::array<bool, kJointCount> excluded{};
  // After selection, each joint's selected type refined on rotations and translations together
  // (joint_refinement.h), from the postures its outlier test kept (JointModel::refined), and
  // the bootstrap refits the same way. On the phantom it brings hinges, MCPs and CMC1 closer to
  // the truth on average (the fitting benchmark's --coverage).
  bool refine_selected = true;
  // The selected types' axis uncertainty (axis_uncertainty.h); resamples = 0: none.
  BootstrapOptions bootstrap;
  // With joint.loocv, the cross-validation is computed for the types the rule may choose and
  // the types before them: under the limits (and bic) rule each type in JointType order up to
  // the first that meets the limits (every type when none does), and the selected type; under
  // `loocv`, every type. A type after the first that meets the limits is beaten by a simpler
  // one whatever its cross-validation says, which is most of the work (3ona alone is 60 % of
  // it). true: every type is cross-validated (for comparing types at other limits).
  bool cross_validate_every_type = false;

  // `simple` (9 deg, 6 mm), `intermediate` (6 deg, 3 mm), `complex` (3 deg, 2 mm): Fig. 7.
  // `mocap`: Section II-F's joint set for motion capture at the intermediate limits - one joint
  // for the palm (IMC4, a hinge, between MC2 and the palm segment; IMC3 and IMC5 excluded),
  // CMC1 2na, the MCPs 2oia, every other joint 1a; the two-stage fit (refine_selected off).
  static StatusOr<HandFitOptions> Preset(std::string_view name);
  bool IsValid(std::string* why) const;
};

struct Coordinate {
  std::string name;  // "MCP2_flexion"
  MotionRole role;
  std::array<double, 2> range_deg;  // over the kept postures and the reference (0)
};

struct JointModel {
  Joint joint = Joint::kMCP2;
  bool fitted = false;              // false: too few postures observed this joint
  JointType type = JointType::k1a;  // the selected type
  bool pinned = false;
  bool meets_limits = false;
  // Every type, in JointType order, as the paper fits them (eq. 11, then eq. 13): what type
  // selection compares.
  std::vector<JointTypeFitResult> candidates;
  // The type FitHand selected, refined on rotations and translations together
  // (HandFitOptions::refine_selected): what selected() returns while that type is selected.
  // meets_limits and the cross-validation stay the candidate's, which chose it.
  std::optional<JointTypeFitResult> refined;
  // Simpler types the selected one cannot be told apart from (type_selection.h).
  std::vector<JointType> indistinguishable_from;
  std::vector<std::vector<MotionRole>> roles;  // per candidate, one per coordinate

  const JointTypeFitResult& selected() const {
    return refined && refined->type == type ? *refined : candidates[static_cast<int>(type)];
  }
  JointTypeFitResult& selected() {
    return refined && refined->type == type ? *refined : candidates[static_cast<int>(type)];
  }
  std::vector<Coordinate> Coordinates() const;  // of the selected type
};

struct HandFit {
  ModelLimits limits;
  Selection selection = Selection::kLimits;
  HandFrame frame;
  std::array<JointModel, kJointCount> joints;
  std::vector<std::string> postures;  // every posture of the pose set
  int dof = 0;                        // of the selected types, fitted joints only

  // Every fitted joint's selected axes (unfitted ones: a hinge that never moves).
  std::array<JointAxes, kJointCount> SelectedAxes() const;
  // The selected types' coordinates in one posture (zeros where it was not observed).
  JointCoordinates CoordinatesOf(const std::string& posture) const;
};

StatusOr<HandFit> FitHand(const PoseSet& poses, const HandFitOptions& options,
                          ParallelFor& parallel, Progress& progress);

// Selects every joint's type again for other limits, pins or rule, from the candidates already
// fitted (no refitting: a model at another preset costs nothing). A newly selected type is
// its two-stage fit, with no axis uncertainty (FitHand refines, and computes the uncertainty
// of, only the types it selects itself; JointModel::refined returns when that type is
// selected again), and may have no
// cross-validation (FitHand computes it for the types its own rule may choose; fit with
// cross_validate_every_type to re-select at stricter limits or by `loocv` - without every
// type's cross-validation `loocv` falls back to the full-data discrepancies).
void SelectTypes(HandFit& fit, const ModelLimits& limits,
                 const std::array<std::optional<JointType>, kJointCount>& pinned = {},
                 Selection selection = Selection::kLimits);

}  // namespace handkin
