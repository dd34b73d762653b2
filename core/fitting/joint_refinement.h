// Rotations and translations together: the axes, their positions and every posture's angles
// refined on
//   sum_j rho_j^T Cov_j^-1 rho_j / 3,   rho_j = (log(R_mj^T R_rj), t_mj - t_rj)
// (eqs. 11 and 13 in one objective), started from the paper's two-stage fit (eq. 11, then
// eq. 13). Cov_j is the posture's residual covariance: eq. 12's and eq. 16's variances, and
// what the proximal bone's rotational error does to eq. 8's displacement - it moves the child's
// centroid over the lever between the centroids, in step with the rotation's own error. With
// eq. 16's weights alone (that term left out, rotation and translation independent) the
// refinement placed hinge axes better but turned them worse than the two-stage fit; with it,
// both better (the fitting benchmark's --coverage prints model, two-stage and SARA per axis).
//
// It is what fixes a 3ona joint's frame at all (rotations alone leave three orthogonal axes
// free); the selected type of every joint is refined so (HandFitOptions::refine_selected), and
// any type with JointFitOptions::refine_jointly.
#pragma once

#include <span>
#include <vector>

#include "core/fitting/joint_observations.h"
#include "core/fitting/rotation_fit.h"

namespace handkin {

// Where the two bones' centroids are in the reference posture (JointObservations').
struct JointCentroids {
  Eigen::Vector3d parent, child;
};

// Refines `start` (axes, coupling, angles) and `points` (one per axis; all equal for
// intersecting types) on rows other than `skip`. A point's place along its own axis, which no
// motion shows, is pinned near `reference_point`. Returns the refined fit; `points` in and
// out; `combined_cost` receives the objective above.
RotationFit RefineJointly(std::span<const JointObservation> rows, const JointCentroids& centroids,
                          const Eigen::Vector3d& reference_point, JointType type, int skip,
                          const RotationFit& start, std::vector<Eigen::Vector3d>& points,
                          const RotationFitOptions& options, double* combined_cost);

// The angles that bring one posture's rotation and centroid displacement closest to the model
// (axes, points and coupling held), by the same objective: how near the model gets to a pose
// it was not fitted to.
std::vector<double> FitAnglesJointly(const JointObservation& row, const JointCentroids& centroids,
                                     JointType type, const std::vector<Eigen::Vector3d>& axes,
                                     const std::vector<Eigen::Vector3d>& points, double coupling,
                                     const std::vector<double>& start,
                                     const RotationFitOptions& options);

}  // namespace handkin
