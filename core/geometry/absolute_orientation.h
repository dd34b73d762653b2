// Closed-form absolute orientation (Horn, "Closed-form solution of absolute orientation using
// unit quaternions", JOSA A 4(4), 1987): the rigid motion (R, t) minimising
// sum_i w_i |R x_i + t - y_i|^2 over point correspondences x_i -> y_i.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <span>

#include "core/geometry/rigid_transform.h"

namespace handkin {

// Horn's special solution for three points (his section on coplanar points): rotate the
// plane of x onto the plane of y, then turn within the plane by the angle that is optimal in
// closed form. Exact least squares, no eigen-decomposition: this is the inner loop of
// registration. Returns nullopt if either triangle is degenerate (collinear or coincident
// points), where the rotation is not determined.
std::optional<RigidTransform> AlignThreePoints(const std::array<Eigen::Vector3d, 3>& x,
                                               const std::array<Eigen::Vector3d, 3>& y);

// Horn's quaternion method for n >= 3 correspondences: the rotation is the eigenvector of the
// largest eigenvalue of the 4x4 matrix N built from the cross-covariance. weights may be
// empty (all 1). Returns nullopt for fewer than 3 points, non-positive total weight, or a
// degenerate (collinear) configuration.
std::optional<RigidTransform> AlignPoints(std::span<const Eigen::Vector3d> x,
                                          std::span<const Eigen::Vector3d> y,
                                          std::span<const double> weights = {});

}  // namespace handkin
