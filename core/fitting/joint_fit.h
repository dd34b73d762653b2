// One joint fitted with one joint type: axis orientations and angles (eq. 11, rotation_fit.h),
// then axis positions (eq. 13), then both refined together on rotations and translations
// (joint_refinement.h; optional), the discrepancies between measured and modelled motion, and
// leave-one-out cross-validation (Section II-E).
//
// Positions: the modelled displacement of the distal centroid (eq. 14 for intersecting axes,
// eq. 15 otherwise) is linear in the axis points, so eq. 13 is a weighted linear least-squares
// problem and is solved exactly. A point's position along its own axis moves nothing and
// cannot be seen in the data; it is pinned, by a vanishing Tikhonov term, to the point
// nearest the joint (midway between the two bones' centroids).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/fitting/joint_observations.h"
#include "core/fitting/rotation_fit.h"
#include "core/kinematics/joint_axes.h"

namespace handkin {

struct Discrepancy {
  double rot_mean_deg = 0;  // weighted by w_r (eq. 12)
  double rot_max_deg = 0;
  double trans_mean_mm = 0;  // weighted by w_t (eq. 16)
  double trans_max_mm = 0;
};

struct JointFitOptions {
  RotationFitOptions rotation;
  // After eq. 11 and eq. 13, refine axes, positions and angles on rotations and translations
  // together (joint_refinement.h). Off, as the paper fits: on the phantom it turns hinge axes
  // further from the truth (1.47 -> 1.70 degrees mean) while placing them better (0.84 ->
  // 0.39 mm), because a relative displacement (eq. 8) inherits the proximal bone's rotational
  // error over the distance between the centroids, which eq. 16's weights do not count; see
  // the fitting benchmark. 3ona joints are always refined so (they need it).
  bool refine_jointly = false;
  bool loocv = true;
  // The leave-one-out refits start from the full-data fit, a posture's worth away from their
  // optimum; a looser tolerance there changes the cross-validation figures by far less than
  // their own spread and makes them several times faster (see the fitting benchmark).
  RotationFitOptions loocv_rotation{.max_iterations = 50, .tolerance = 1e-6};
};

// How well one fitted axis is known (core/fitting/axis_uncertainty.h computes it).
struct AxisUncertainty {
  double direction_deg_95 = 0;  // half-angle of the cone holding 95 % of the resampled axes
  double position_mm_95 = 0;    // radius, at the axis point nearest the joint
  std::string method = "bootstrap";
  int resamples = 0;
};

struct JointTypeFitResult {
  Joint joint = Joint::kMCP2;
  JointType type = JointType::k1a;
  JointAxes axes;                           // reference posture, scanner frame
  std::vector<std::string> postures;        // one per observation row
  std::vector<std::vector<double>> angles;  // per posture, radians
  std::vector<double> rot_error_deg;        // per posture
  std::vector<double> trans_error_mm;       // per posture
  Discrepancy discrepancy;
  std::optional<Discrepancy> loocv;  // left-out postures' errors, weighted means and maxima
  double cost = 0;                   // eq. 11
  bool converged = false;
  // One per axis; empty unless computed (FitHand does it for the selected types).
  std::vector<AxisUncertainty> uncertainty;
};

// The joint's reference point: midway between its bones' centroids.
Eigen::Vector3d JointReferencePoint(const JointObservations& obs);

// Eq. 13 for given axes and angles; rows other than `skip`. Returns one point per axis (all
// equal for intersecting types).
std::vector<Eigen::Vector3d> FitAxisPositions(const JointObservations& obs, JointType type,
                                              const std::vector<Eigen::Vector3d>& directions,
                                              double coupling,
                                              const std::vector<std::vector<double>>& angles,
                                              int skip);

JointTypeFitResult FitJointType(const JointObservations& obs, JointType type,
                                const JointFitOptions& options);

}  // namespace handkin
