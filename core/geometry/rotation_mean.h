// The mean rotation of eq. 3: the rotation minimising the (weighted) sum of squared angular
// distances to a set of rotations (the geodesic L2 or Karcher mean).
//
// Started at the chordal mean (the rotation nearest to the weighted sum of the matrices) and
// refined by the Riemannian gradient step R <- R exp(sum w_i log(R^T R_i) / sum w_i)
// (Hartley et al., "Rotation averaging", IJCV 2013). The minimiser is unique when all
// rotations lie within pi/2 of one another, which holds for a cluster of pose estimates.
#pragma once

#include <Eigen/Core>
#include <span>

namespace handkin {

struct RotationMeanOptions {
  int max_iterations = 100;
  // Stop once the update step is smaller than this angle (radians).
  double step_tolerance = 1e-12;
};

struct RotationMean {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  int iterations = 0;
  bool converged = false;
};

// The chordal L2 mean: ProjectToRotation(sum w_i R_i). weights may be empty (all 1).
// Requires at least one rotation and, if given, one positive weight per rotation.
Eigen::Matrix3d ChordalMeanRotation(std::span<const Eigen::Matrix3d> rotations,
                                    std::span<const double> weights = {});

// eq. 3. Same requirements as ChordalMeanRotation.
RotationMean MeanRotation(std::span<const Eigen::Matrix3d> rotations,
                          std::span<const double> weights = {},
                          const RotationMeanOptions& options = {});

}  // namespace handkin
