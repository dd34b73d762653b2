#include "core/fitting/rotation_fit.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <algorithm>
#include <array>
#include <cmath>

#include "core/fitting/rotation_jet.h"
#include "core/fitting/solver_support.h"
#include "core/geometry/rotation.h"

namespace handkin {
namespace {

using fitting_internal::InitialAngles;
using fitting_internal::ParameterBuffer;
using fitting_internal::RowMajor;
using fitting_internal::SolverOptions;
using jet::AxesOf;
using jet::Multiply;
using jet::Rot;
using jet::RotationResidual;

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

RotationFit SolveFrom(std::span<const JointObservation> rows, JointType type, int skip,
                      const std::vector<Eigen::Vector3d>& start_axes, double start_coupling,
                      const std::vector<std::vector<double>>* start_q,
                      const RotationFitOptions& o) {
  const JointTypeInfo& info = InfoOf(type);
  const bool frame = InfoOf(type).parametrisation == AxisParametrisation::kOrthonormalFrame;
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
  RotationFit fit;
  fit.q.assign(rows.size(), {});
  size_t angle_values = 0;
  for (size_t j = 0; j < rows.size(); ++j) {
    if (static_cast<int>(j) == skip) continue;
    fit.q[j] = start_q && !(*start_q)[j].empty()
                   ? (*start_q)[j]
                   : InitialAngles(rows[j].rotation, type, axes, start_coupling);
    angle_values += fit.q[j].size();
  }
  // The axes, the coupling, then every posture's angles: one buffer (solver_support.h).
  ParameterBuffer buffer(p.size() + 1 + angle_values);
  double* axis_block = buffer.Add(p);
  double* coupling = buffer.Add(std::span<const double>(&start_coupling, 1));
  std::vector<double*> angles(rows.size(), nullptr);
  for (size_t j = 0; j < rows.size(); ++j)
    if (!fit.q[j].empty()) angles[j] = buffer.Add(fit.q[j]);

  ceres::Problem problem;
  for (size_t j = 0; j < rows.size(); ++j) {
    if (!angles[j]) continue;
    const double scale = std::sqrt(rows[j].w_r);
    if (info.coupled) {
      // The longitudinal axis stays perpendicular to the hinge (an orthonormal frame).
      auto* f = new CoupledResidual<true>{{}, scale};
      RowMajor(rows[j].rotation, f->measured);
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<CoupledResidual<true>, 3, 4, 1, 1>(f), nullptr,
          axis_block, coupling, angles[j]);
      continue;
    }
    auto add = [&](auto* f, auto* c) {
      RowMajor(rows[j].rotation, f->measured);
      f->scale = scale;
      problem.AddResidualBlock(c, nullptr, axis_block, angles[j]);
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
  if (frame) {
    problem.SetManifold(axis_block, new ceres::QuaternionManifold);
  } else if (info.axes == 1) {
    problem.SetManifold(axis_block, new ceres::SphereManifold<3>);
  } else {
    problem.SetManifold(
        axis_block, new ceres::ProductManifold<ceres::SphereManifold<3>, ceres::SphereManifold<3>>);
  }
  ceres::Solver::Options options = SolverOptions(o);
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (double* block : angles)
    if (block) ordering->AddElementToGroup(block, 0);
  ordering->AddElementToGroup(axis_block, 1);
  if (info.coupled) ordering->AddElementToGroup(coupling, 1);
  options.linear_solver_ordering.reset(ordering);
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);

  for (size_t j = 0; j < rows.size(); ++j)
    if (angles[j]) std::copy_n(angles[j], fit.q[j].size(), fit.q[j].begin());
  double a[3][3];
  if (frame) {
    AxesOf<true>(axis_block, info.axes, a);
  } else {
    AxesOf<false>(axis_block, info.axes, a);
  }
  for (int k = 0; k < info.axes; ++k) fit.axes.emplace_back(a[k][0], a[k][1], a[k][2]);
  fit.coupling = *coupling;
  fit.cost = 2.0 * summary.final_cost;
  fit.converged = summary.termination_type == ceres::CONVERGENCE;
  fit.iterations = static_cast<int>(summary.iterations.size());
  return fit;
}

}  // namespace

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
  for (const auto& start : InfoOf(type).starts(e)) {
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
