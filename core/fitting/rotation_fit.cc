#include "core/fitting/rotation_fit.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <algorithm>
#include <array>
#include <cmath>
#include <mutex>

#include "core/fitting/joint_types/joint_type_fit.h"
#include "core/fitting/rotation_jet.h"
#include "core/geometry/rotation.h"

namespace handkin {
namespace {

using jet::Multiply;
using jet::Rot;

// The rotation vector of R^T M, scaled: its length is sqrt(w) angdist(R, M).
template <typename T>
void RotationResidual(const T* r, const double* measured, double scale, T* residual) {
  T m[9];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      m[3 * i + j] = r[i] * measured[j] + r[3 + i] * measured[3 + j] + r[6 + i] * measured[6 + j];
    }
  }
  ceres::RotationMatrixToAngleAxis(ceres::RowMajorAdapter3x3(static_cast<const T*>(m)), residual);
  for (int i = 0; i < 3; ++i) residual[i] *= scale;
}

// Axes from the parameter block: columns of a quaternion's rotation, or unit vectors as they are.
template <bool kFrame, typename T>
void AxesOf(const T* p, int count, T axes[3][3]) {
  if constexpr (kFrame) {
    T r[9];
    ceres::QuaternionToRotation(p, r);  // row-major
    for (int k = 0; k < count; ++k) {
      for (int i = 0; i < 3; ++i) axes[k][i] = r[3 * i + k];
    }
  } else {
    for (int k = 0; k < count; ++k) {
      for (int i = 0; i < 3; ++i) axes[k][i] = p[3 * k + i];
    }
  }
}

template <int kAxes, bool kFrame>
struct UncoupledResidual {
  double measured[9];
  double scale;

  template <typename T>
  bool operator()(const T* p, const T* q, T* residual) const {
    T axes[3][3];
    AxesOf<kFrame>(p, kAxes, axes);
    T r[9] = {T(1), T(0), T(0), T(0), T(1), T(0), T(0), T(0), T(1)};
    for (int k = 0; k < kAxes; ++k) {
      T rk[9], next[9];
      Rot(axes[k], q[k], rk);
      Multiply(r, rk, next);
      for (int i = 0; i < 9; ++i) r[i] = next[i];
    }
    RotationResidual(r, measured, scale, residual);
    return true;
  }
};

template <bool kFrame>
struct CoupledResidual {
  double measured[9];
  double scale;

  template <typename T>
  bool operator()(const T* p, const T* coupling, const T* q, T* residual) const {
    T axes[3][3];
    AxesOf<kFrame>(p, 2, axes);
    T r1[9], r2[9], r[9];
    Rot(axes[0], q[0], r1);
    Rot(axes[1], coupling[0] * q[0], r2);
    Multiply(r1, r2, r);
    RotationResidual(r, measured, scale, residual);
    return true;
  }
};

// Rotation and centroid displacement of a three-axis chain about lines (eq. 15), for the
// joint refinement of 3ona joints.
struct CombinedResidual {
  double measured[9];
  double displacement[3];
  double centroid[3];
  double scale_r, scale_t;

  template <typename T>
  bool operator()(const T* frame, const T* points, const T* q, T* residual) const {
    T axes[3][3];
    AxesOf<true>(frame, 3, axes);
    // x' = M1 M2 M3 x with Mk x = R_k (x - p_k) + p_k, applied to the centroid.
    T r[9] = {T(1), T(0), T(0), T(0), T(1), T(0), T(0), T(0), T(1)};
    T t[3] = {T(0), T(0), T(0)};
    for (int k = 0; k < 3; ++k) {
      T rk[9];
      Rot(axes[k], q[k], rk);
      // (R, t) * Mk = (R R_k, R (p_k - R_k p_k) + t)
      const T* pk = points + 3 * k;
      T u[3];
      for (int i = 0; i < 3; ++i)
        u[i] = pk[i] - (rk[3 * i] * pk[0] + rk[3 * i + 1] * pk[1] + rk[3 * i + 2] * pk[2]);
      T nt[3], nr[9];
      for (int i = 0; i < 3; ++i)
        nt[i] = r[3 * i] * u[0] + r[3 * i + 1] * u[1] + r[3 * i + 2] * u[2] + t[i];
      Multiply(r, rk, nr);
      for (int i = 0; i < 9; ++i) r[i] = nr[i];
      for (int i = 0; i < 3; ++i) t[i] = nt[i];
    }
    RotationResidual(r, measured, scale_r, residual);
    for (int i = 0; i < 3; ++i) {
      const T moved =
          r[3 * i] * centroid[0] + r[3 * i + 1] * centroid[1] + r[3 * i + 2] * centroid[2] + t[i];
      residual[3 + i] = scale_t * (moved - centroid[i] - displacement[i]);
    }
    return true;
  }
};

void RowMajor(const Eigen::Matrix3d& m, double* out) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out[3 * i + j] = m(i, j);
  }
}

// A vanishing pull of the axis points towards the joint's reference point: a point's place
// along its own axis moves nothing, and without the pull the normal equations are singular
// (see FitAxisPositions, which pins it the same way).
struct PointPrior {
  double reference[3];
  double scale;

  template <typename T>
  bool operator()(const T* points, T* residual) const {
    for (int k = 0; k < 3; ++k) {
      for (int i = 0; i < 3; ++i) residual[3 * k + i] = scale * (points[3 * k + i] - reference[i]);
    }
    return true;
  }
};

ceres::CostFunction* CombinedCost(const JointObservation& row,
                                  const Eigen::Vector3d& child_centroid) {
  auto* f = new CombinedResidual{};
  RowMajor(row.rotation, f->measured);
  for (int i = 0; i < 3; ++i) {
    f->displacement[i] = row.displacement[i];
    f->centroid[i] = child_centroid[i];
  }
  f->scale_r = std::sqrt(row.w_r);
  f->scale_t = std::sqrt(row.w_t);
  return new ceres::AutoDiffCostFunction<CombinedResidual, 6, 4, 9, 3>(f);
}

// A joint angle lies within half a turn of the reference posture. Without the bound,
// near-parallel axes can cancel each other's turns (a 2cia fit with coupling -1 and angles of
// 200 degrees): the same rotations, but angles that mean nothing.
void BoundAngles(ceres::Problem& problem, std::vector<std::vector<double>>& q) {
  for (std::vector<double>& angles : q) {
    if (angles.empty() || !problem.HasParameterBlock(angles.data())) continue;
    for (int k = 0; k < static_cast<int>(angles.size()); ++k) {
      angles[k] = std::clamp(angles[k], -M_PI, M_PI);
      problem.SetParameterLowerBound(angles.data(), k, -M_PI);
      problem.SetParameterUpperBound(angles.data(), k, M_PI);
    }
  }
}

// The unit quaternion whose rotation has the given orthonormal axes as its first two columns.
std::array<double, 4> FrameQuaternion(const std::vector<Eigen::Vector3d>& axes) {
  Eigen::Matrix3d r;
  r.col(0) = axes[0];
  r.col(1) = axes[1];
  r.col(2) = axes[0].cross(axes[1]);
  const Eigen::Quaterniond q(r);
  return {q.w(), q.x(), q.y(), q.z()};
}

// Angles whose combined rotation vector matches the measurement's in the least-squares sense:
// exact for one axis, a fair start for more.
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

// Unit axes, made exactly orthonormal (right-handed completion) for frame types.
std::vector<Eigen::Vector3d> Normalised(const std::vector<Eigen::Vector3d>& start, bool frame,
                                        int count) {
  std::vector<Eigen::Vector3d> axes;
  for (int k = 0; k < count; ++k) axes.push_back(start[k].normalized());
  if (frame) {
    axes[1] = (axes[1] - axes[1].dot(axes[0]) * axes[0]).normalized();
    if (count == 3)
      axes[2] = axes[0].cross(axes[1]) * (axes[0].cross(axes[1]).dot(start[2]) < 0 ? -1.0 : 1.0);
  }
  return axes;
}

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

RotationFit SolveFrom(std::span<const JointObservation> rows, JointType type, int skip,
                      const std::vector<Eigen::Vector3d>& start_axes, double start_coupling,
                      const std::vector<std::vector<double>>* start_q,
                      const RotationFitOptions& o) {
  const JointTypeInfo& info = InfoOf(type);
  const bool frame = FitOf(type).parametrisation == AxisParametrisation::kOrthonormalFrame;
  const std::vector<Eigen::Vector3d> axes = Normalised(start_axes, frame, info.axes);

  std::vector<double> p;
  if (frame) {
    Eigen::Matrix3d r;
    r.col(0) = axes[0];
    r.col(1) = axes[1];
    r.col(2) = axes[0].cross(axes[1]);
    const Eigen::Quaterniond quat(r);
    p = {quat.w(), quat.x(), quat.y(), quat.z()};
  } else {
    for (const auto& a : axes) p.insert(p.end(), a.data(), a.data() + 3);
  }
  double coupling = start_coupling;

  RotationFit fit;
  fit.q.assign(rows.size(), {});
  ceres::Problem problem;
  for (size_t j = 0; j < rows.size(); ++j) {
    if (static_cast<int>(j) == skip) continue;
    fit.q[j] = start_q && !(*start_q)[j].empty()
                   ? (*start_q)[j]
                   : InitialAngles(rows[j].rotation, type, axes, coupling);
    const double scale = std::sqrt(rows[j].w_r);
    ceres::CostFunction* cost = nullptr;
    if (info.coupled) {
      // The longitudinal axis stays perpendicular to the hinge (an orthonormal frame).
      auto* f = new CoupledResidual<true>{{}, scale};
      RowMajor(rows[j].rotation, f->measured);
      cost = new ceres::AutoDiffCostFunction<CoupledResidual<true>, 3, 4, 1, 1>(f);
      problem.AddResidualBlock(cost, nullptr, p.data(), &coupling, fit.q[j].data());
      continue;
    }
    auto add = [&](auto* f, auto* c) {
      RowMajor(rows[j].rotation, f->measured);
      f->scale = scale;
      problem.AddResidualBlock(c, nullptr, p.data(), fit.q[j].data());
    };
    if (frame && info.axes == 2) {
      auto* f = new UncoupledResidual<2, true>{};
      add(f, new ceres::AutoDiffCostFunction<UncoupledResidual<2, true>, 3, 4, 2>(f));
    } else if (frame) {
      auto* f = new UncoupledResidual<3, true>{};
      add(f, new ceres::AutoDiffCostFunction<UncoupledResidual<3, true>, 3, 4, 3>(f));
    } else if (info.axes == 1) {
      auto* f = new UncoupledResidual<1, false>{};
      add(f, new ceres::AutoDiffCostFunction<UncoupledResidual<1, false>, 3, 3, 1>(f));
    } else {
      auto* f = new UncoupledResidual<2, false>{};
      add(f, new ceres::AutoDiffCostFunction<UncoupledResidual<2, false>, 3, 6, 2>(f));
    }
  }
  if (problem.NumResidualBlocks() == 0) return fit;
  BoundAngles(problem, fit.q);
  if (frame) {
    problem.SetManifold(p.data(), new ceres::QuaternionManifold);
  } else if (info.axes == 1) {
    problem.SetManifold(p.data(), new ceres::SphereManifold<3>);
  } else {
    problem.SetManifold(
        p.data(), new ceres::ProductManifold<ceres::SphereManifold<3>, ceres::SphereManifold<3>>);
  }
  ceres::Solver::Options options = SolverOptions(o);
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (size_t j = 0; j < rows.size(); ++j) {
    if (!fit.q[j].empty()) ordering->AddElementToGroup(fit.q[j].data(), 0);
  }
  ordering->AddElementToGroup(p.data(), 1);
  if (info.coupled) ordering->AddElementToGroup(&coupling, 1);
  options.linear_solver_ordering.reset(ordering);
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);

  double a[3][3];
  if (frame) {
    AxesOf<true>(p.data(), info.axes, a);
  } else {
    AxesOf<false>(p.data(), info.axes, a);
  }
  for (int k = 0; k < info.axes; ++k) fit.axes.emplace_back(a[k][0], a[k][1], a[k][2]);
  fit.coupling = coupling;
  fit.cost = 2.0 * summary.final_cost;
  fit.converged = summary.termination_type == ceres::CONVERGENCE;
  fit.iterations = static_cast<int>(summary.iterations.size());
  return fit;
}

}  // namespace

RotationFit RefineJointly(std::span<const JointObservation> rows,
                          const Eigen::Vector3d& child_centroid,
                          const Eigen::Vector3d& reference_point, int skip,
                          const RotationFit& start, std::vector<Eigen::Vector3d>& points,
                          const RotationFitOptions& o, double* combined_cost) {
  RotationFit fit = start;
  std::array<double, 4> frame_quaternion = FrameQuaternion(start.axes);
  double* frame = frame_quaternion.data();
  double p[9];
  for (int k = 0; k < 3; ++k) {
    for (int i = 0; i < 3; ++i) p[3 * k + i] = points[k][i];
  }
  ceres::Problem problem;
  double total_w_t = 0;
  for (size_t j = 0; j < rows.size(); ++j) {
    if (static_cast<int>(j) == skip || fit.q[j].empty()) continue;
    problem.AddResidualBlock(CombinedCost(rows[j], child_centroid), nullptr, frame, p,
                             fit.q[j].data());
    total_w_t += rows[j].w_t;
  }
  auto* prior = new PointPrior{{reference_point[0], reference_point[1], reference_point[2]},
                               std::sqrt(1e-10 * total_w_t)};
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PointPrior, 9, 9>(prior), nullptr, p);
  problem.SetManifold(frame, new ceres::QuaternionManifold);
  ceres::Solver::Options options = SolverOptions(o);
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (size_t j = 0; j < rows.size(); ++j) {
    if (!fit.q[j].empty() && static_cast<int>(j) != skip)
      ordering->AddElementToGroup(fit.q[j].data(), 0);
  }
  ordering->AddElementToGroup(frame, 1);
  ordering->AddElementToGroup(p, 1);
  options.linear_solver_ordering.reset(ordering);
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  double a[3][3];
  AxesOf<true>(frame, 3, a);
  fit.axes.clear();
  for (int k = 0; k < 3; ++k) {
    fit.axes.emplace_back(a[k][0], a[k][1], a[k][2]);
    points[k] = Eigen::Vector3d(p[3 * k], p[3 * k + 1], p[3 * k + 2]);
  }
  fit.converged = summary.termination_type == ceres::CONVERGENCE;
  if (combined_cost) *combined_cost = 2.0 * summary.final_cost;
  return fit;
}

std::vector<double> FitAnglesJointly(const JointObservation& row,
                                     const Eigen::Vector3d& child_centroid,
                                     const std::vector<Eigen::Vector3d>& axes,
                                     const std::vector<Eigen::Vector3d>& points,
                                     const std::vector<double>& start,
                                     const RotationFitOptions& options) {
  std::vector<double> q =
      start.empty() ? InitialAngles(row.rotation, JointType::k3ona, axes, 0.0) : start;
  std::array<double, 4> frame = FrameQuaternion(axes);
  double p[9];
  for (int k = 0; k < 3; ++k) {
    for (int i = 0; i < 3; ++i) p[3 * k + i] = points[k][i];
  }
  ceres::Problem problem;
  problem.AddResidualBlock(CombinedCost(row, child_centroid), nullptr, frame.data(), p, q.data());
  problem.SetParameterBlockConstant(frame.data());
  problem.SetParameterBlockConstant(p);
  ceres::Solver::Options s = SolverOptions(options);
  s.linear_solver_type = ceres::DENSE_QR;
  ceres::Solver::Summary summary;
  ceres::Solve(s, &problem, &summary);
  return q;
}

Eigen::Matrix3d HelicalDirections(std::span<const JointObservation> rows, int skip) {
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (size_t j = 0; j < rows.size(); ++j) {
    if (static_cast<int>(j) == skip) continue;
    const Eigen::Vector3d v = RotationVectorFromMatrix(rows[j].rotation);
    scatter += rows[j].w_r * v * v.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  Eigen::Matrix3d e;
  e << eig.eigenvectors().col(2), eig.eigenvectors().col(1), eig.eigenvectors().col(0);
  return e;
}

RotationFit FitRotations(std::span<const JointObservation> rows, JointType type, int skip,
                         const RotationFitOptions& options, const RotationFit* extra_start) {
  RotationFit best;
  best.cost = INFINITY;
  auto consider = [&](RotationFit fit) {
    if (fit.cost < best.cost) best = std::move(fit);
  };
  if (extra_start && !extra_start->axes.empty()) {
    consider(SolveFrom(rows, type, skip, extra_start->axes, extra_start->coupling, &extra_start->q,
                       options));
    return best;  // a warm start (leave-one-out) needs no other
  }
  for (RotationFit& fit : FitRotationsFromEachStart(rows, type, skip, options))
    consider(std::move(fit));
  return best;
}

std::vector<RotationFit> FitRotationsFromEachStart(std::span<const JointObservation> rows,
                                                   JointType type, int skip,
                                                   const RotationFitOptions& options) {
  std::vector<RotationFit> fits;
  const Eigen::Matrix3d e = HelicalDirections(rows, skip);
  for (const auto& start : FitOf(type).starts(e)) {
    fits.push_back(SolveFrom(rows, type, skip, start, 0.0, nullptr, options));
  }
  return fits;
}

std::vector<double> FitAngles(const Eigen::Matrix3d& measured, JointType type,
                              const std::vector<Eigen::Vector3d>& axes, double coupling,
                              const std::vector<double>& start, const RotationFitOptions& options) {
  // The axes are held: a one-posture problem in the angles only.
  const JointTypeInfo& info = InfoOf(type);
  std::vector<double> q = start.empty() ? InitialAngles(measured, type, axes, coupling) : start;
  ceres::Problem problem;
  double a[9] = {0};
  for (int k = 0; k < info.axes; ++k) {
    for (int i = 0; i < 3; ++i) a[3 * k + i] = axes[k][i];
  }
  double c = coupling;
  if (info.coupled) {
    auto* f = new CoupledResidual<false>{{}, 1.0};
    RowMajor(measured, f->measured);
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<CoupledResidual<false>, 3, 6, 1, 1>(f),
                             nullptr, a, &c, q.data());
    problem.SetParameterBlockConstant(&c);
  } else if (info.axes == 1) {
    auto* f = new UncoupledResidual<1, false>{{}, 1.0};
    RowMajor(measured, f->measured);
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<UncoupledResidual<1, false>, 3, 3, 1>(f), nullptr, a,
        q.data());
  } else if (info.axes == 2) {
    auto* f = new UncoupledResidual<2, false>{{}, 1.0};
    RowMajor(measured, f->measured);
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<UncoupledResidual<2, false>, 3, 6, 2>(f), nullptr, a,
        q.data());
  } else {
    auto* f = new UncoupledResidual<3, false>{{}, 1.0};
    RowMajor(measured, f->measured);
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<UncoupledResidual<3, false>, 3, 9, 3>(f), nullptr, a,
        q.data());
  }
  problem.SetParameterBlockConstant(a);
  ceres::Solver::Options s = SolverOptions(options);
  s.linear_solver_type = ceres::DENSE_QR;
  ceres::Solver::Summary summary;
  ceres::Solve(s, &problem, &summary);
  return q;
}

}  // namespace handkin
