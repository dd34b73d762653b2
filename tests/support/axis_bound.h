// The Cramer-Rao bound of a joint's axes: how well any unbiased estimator could know them
// from the two bones' poses of every posture, given the noise those poses carry.
//
// The measurements are what registration reports per bone and posture: a rotation whose error
// is a small world-frame turn with sigma_r / sqrt(3) per component (radians) and a centroid
// displacement with sigma_t / sqrt(3) per component (mm) - the noise NoisyTruthPoses draws.
// The model is the joint's: the distal bone's motion is the proximal bone's motion followed by
// the joint's motion (JointAxes::Motion). Unknowns are the joint's axis parameters and, per
// posture, the proximal bone's pose (6) and the joint's coordinates (nuisances, eliminated by
// the Schur complement of the Fisher information). The Jacobian is taken by central
// differences at the truth.
//
// Both the rotations and the translations inform the bound, so it is the limit for the fit
// that refines axes against both (joint_refinement); for a hinge it is below the
// rotations-only bound of eq. 11.
#pragma once

#include <vector>

#include "core/phantom/phantom.h"

namespace handkin {

struct AxisBound {
  double direction_deg_rms = 0;  // sqrt(E |direction error|^2)
  double position_mm_rms = 0;    // the axis line's offset at the point nearest `at`
};

struct JointBound {
  std::vector<AxisBound> axes;  // one per axis of the joint's true type; empty where singular
  // How far the truth's distal poses are from the model's composition (rad or mm): a check
  // that the bound is of the phantom's own kinematics.
  double model_mismatch = 0;
};

// Over the truth's postures (the reference's excluded, as the fit excludes it). `at` is where
// the position is judged (the joint's reference point).
JointBound JointAxisBound(const PhantomTruth& truth, Joint joint, double sigma_r, double sigma_t,
                          const Eigen::Vector3d& at);

}  // namespace handkin
