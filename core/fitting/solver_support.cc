#include "core/fitting/solver_support.h"

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <mutex>

#include "core/geometry/rotation.h"

namespace handkin::fitting_internal {
namespace {

// Levenberg-Marquardt recovers from a failed Cholesky step by raising its damping, which
// happens routinely in degenerate fits (a 3ona joint fitted to a hinge's exact motion leaves
// two axes unseen). Ceres warns through glog at every such step; for users that is noise, so
// only errors are logged.
void QuietSolverWarnings() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (FLAGS_minloglevel < google::GLOG_ERROR) FLAGS_minloglevel = google::GLOG_ERROR;
  });
}

}  // namespace

ceres::Solver::Options SolverOptions(const RotationFitOptions& o) {
  QuietSolverWarnings();
  ceres::Solver::Options s;
  s.linear_solver_type = ceres::DENSE_SCHUR;
  s.max_num_iterations = o.max_iterations;
  s.function_tolerance = o.tolerance;
  s.gradient_tolerance = o.tolerance;
  s.parameter_tolerance = o.tolerance;
  s.logging_type = ceres::SILENT;
  s.num_threads = 1;
  return s;
}

double* ParameterBuffer::Add(std::span<const double> start) {
  if (values_.size() + start.size() > values_.capacity()) std::abort();
  double* at = values_.data() + values_.size();
  values_.insert(values_.end(), start.begin(), start.end());
  return at;
}

void BoundAngles(ceres::Problem& problem, double* angles, int count) {
  for (int k = 0; k < count; ++k) {
    angles[k] = std::clamp(angles[k], -M_PI, M_PI);
    problem.SetParameterLowerBound(angles, k, -M_PI);
    problem.SetParameterUpperBound(angles, k, M_PI);
  }
}

std::array<double, 4> FrameQuaternion(const std::vector<Eigen::Vector3d>& axes) {
  Eigen::Matrix3d r;
  r.col(0) = axes[0];
  r.col(1) = axes[1];
  r.col(2) = axes[0].cross(axes[1]);
  const Eigen::Quaterniond q(r);
  return {q.w(), q.x(), q.y(), q.z()};
}

std::vector<double> InitialAngles(const Eigen::Matrix3d& measured, JointType type,
                                  const std::vector<Eigen::Vector3d>& axes, double coupling) {
  const Eigen::Vector3d v = RotationVectorFromMatrix(measured);
  const int dof = InfoOf(type).dof;
  Eigen::MatrixXd a(3, dof);
  if (InfoOf(type).coupled) {
    a.col(0) = axes[0] + coupling * axes[1];
  } else {
    for (int k = 0; k < dof; ++k) a.col(k) = axes[k];
  }
  const Eigen::VectorXd q = a.colPivHouseholderQr().solve(v);
  return {q.data(), q.data() + dof};
}

void RowMajor(const Eigen::Matrix3d& m, double* out) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out[3 * i + j] = m(i, j);
  }
}

}  // namespace handkin::fitting_internal
