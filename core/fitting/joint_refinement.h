// Rotations and translations together: the axes, their positions and every posture's angles
// refined on
//   sum_j w_rj angdist(R_rj, R_mj)^2 + w_tj |t_mj - t_rj|^2
// (eqs. 11 and 13 in one objective, each term in units of its own variance, eqs. 12 and 16),
// started from the paper's two-stage fit (eq. 11, then eq. 13).
//
// It is what fixes a 3ona joint's frame at all (rotations alone leave three orthogonal axes
// free). For the other types it is an option (JointFitOptions::refine_jointly), off by
// default: a relative displacement (eq. 8) carries the proximal bone's rotational error over
// the distance between the centroids, which eq. 16's weights leave out: on the phantom the
// axes come out better placed but worse turned (the fitting benchmark prints both).
#pragma once

#include <span>
#include <vector>

#include "core/fitting/joint_observations.h"
#include "core/fitting/rotation_fit.h"

namespace handkin {

// Refines `start` (axes, coupling, angles) and `points` (one per axis; all equal for
// intersecting types) on rows other than `skip`. A point's place along its own axis, which no
// motion shows, is pinned near `reference_point`. Returns the refined fit; `points` in and
// out; `combined_cost` receives the objective above.
RotationFit RefineJointly(std::span<const JointObservation> rows,
                          const Eigen::Vector3d& child_centroid,
                          const Eigen::Vector3d& reference_point, JointType type, int skip,
                          const RotationFit& start, std::vector<Eigen::Vector3d>& points,
                          const RotationFitOptions& options, double* combined_cost);

// The angles that bring one posture's rotation and centroid displacement closest to the model
// (axes, points and coupling held), by the same objective: how near the model gets to a pose
// it was not fitted to.
std::vector<double> FitAnglesJointly(const JointObservation& row,
                                     const Eigen::Vector3d& child_centroid, JointType type,
                                     const std::vector<Eigen::Vector3d>& axes,
                                     const std::vector<Eigen::Vector3d>& points, double coupling,
                                     const std::vector<double>& start,
                                     const RotationFitOptions& options);

}  // namespace handkin
