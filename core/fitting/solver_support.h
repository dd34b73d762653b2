// What the Ceres fits of core/fitting/ share: solver settings, bounds on joint angles, starting
// angles, and the conversions between axes and parameter blocks. Internal to core/fitting.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <array>
#include <span>
#include <vector>

#include "core/fitting/rotation_fit.h"
#include "core/kinematics/joint_type.h"

namespace handkin::fitting_internal {

// Levenberg-Marquardt with the Schur complement (the angles of each posture eliminated), one
// thread (the fits run in parallel across joints and types), the given tolerances.
ceres::Solver::Options SolverOptions(const RotationFitOptions& o);

// Every parameter block of one problem in one buffer, in the order they are added. Ceres
// orders the blocks of an elimination group by their addresses (ParameterBlockOrdering keeps a
// std::set<double*>), so blocks allocated one by one are eliminated in an order the heap
// decides, and a fit's last digits then change from run to run and with the number of
// threads. Blocks in one buffer keep the order they were added in, and the fit is the same
// to the bit wherever it runs.
class ParameterBuffer {
 public:
  // Room for `capacity` values in all; the addresses Add() returns stay valid.
  explicit ParameterBuffer(size_t capacity) { values_.reserve(capacity); }
  // Ceres holds the addresses: the buffer stays where it is.
  ParameterBuffer(const ParameterBuffer&) = delete;
  ParameterBuffer& operator=(const ParameterBuffer&) = delete;
  // A block with these starting values. Adding beyond the capacity is a programming error
  // and aborts.
  double* Add(std::span<const double> start);

 private:
  std::vector<double> values_;
};

// A joint angle lies within half a turn of the reference posture. The joint refinement needs
// the bound: without it, leave-one-out refits of 3ona joints wander off to frames whose
// angles exceed a half turn (and cross-validate 50 % worse). Clamps the starting values of
// the block of `count` angles at `angles`, which must be in `problem`.
void BoundAngles(ceres::Problem& problem, double* angles, int count);

// The unit quaternion whose rotation has the given orthonormal axes as its first two columns.
std::array<double, 4> FrameQuaternion(const std::vector<Eigen::Vector3d>& axes);

// Angles whose combined rotation vector matches the measurement's in the least-squares sense:
// exact for one axis, a fair start for more.
std::vector<double> InitialAngles(const Eigen::Matrix3d& measured, JointType type,
                                  const std::vector<Eigen::Vector3d>& axes, double coupling);

void RowMajor(const Eigen::Matrix3d& m, double* out);

}  // namespace handkin::fitting_internal
