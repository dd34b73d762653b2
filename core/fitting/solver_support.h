// What the Ceres fits of core/fitting/ share: solver settings, bounds on joint angles, starting
// angles, and the conversions between axes and parameter blocks. Internal to core/fitting.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <array>
#include <vector>

#include "core/fitting/rotation_fit.h"
#include "core/kinematics/joint_type.h"

namespace handkin::fitting_internal {

// Levenberg-Marquardt with the Schur complement (the angles of each posture eliminated), one
// thread (the fits run in parallel across joints and types), the given tolerances.
ceres::Solver::Options SolverOptions(const RotationFitOptions& o);

// A joint angle lies within half a turn of the reference posture. The joint refinement needs
// the bound: without it, leave-one-out refits of 3ona joints wander off to frames whose
// angles exceed a half turn (and cross-validate 50 % worse). Clamps the starting values.
void BoundAngles(ceres::Problem& problem, std::vector<std::vector<double>>& q);

// The unit quaternion whose rotation has the given orthonormal axes as its first two columns.
std::array<double, 4> FrameQuaternion(const std::vector<Eigen::Vector3d>& axes);

// Angles whose combined rotation vector matches the measurement's in the least-squares sense:
// exact for one axis, a fair start for more.
std::vector<double> InitialAngles(const Eigen::Matrix3d& measured, JointType type,
                                  const std::vector<Eigen::Vector3d>& axes, double coupling);

void RowMajor(const Eigen::Matrix3d& m, double* out);

}  // namespace handkin::fitting_internal
