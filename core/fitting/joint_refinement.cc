#include "core/fitting/joint_refinement.h"

#include <ceres/ceres.h>
#include <ceres/normal_prior.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "core/fitting/rotation_jet.h"
#include "core/fitting/solver_support.h"

namespace handkin {
namespace {

using fitting_internal::BoundAngles;
using fitting_internal::FrameQuaternion;
using fitting_internal::InitialAngles;
using fitting_internal::ParameterBuffer;
using fitting_internal::RowMajor;
using fitting_internal::SolverOptions;

// One posture's residual for a joint type with kAxes axes: the scaled rotation vector of
// R_m^T R_r (3) and the scaled centroid displacement error (3). The chain is eq. 15's,
// x' = M_1 M_2 ... M_n x with M_k x = R_k (x - p_k) + p_k; intersecting types share one point.
template <int kAxes, bool kFrame, bool kIntersecting, bool kCoupled>
struct JointResidual {
  double measured[9];
  double displacement[3];
  double centroid[3];
  double scale_r, scale_t;

  template <typename T>
  bool operator()(const T* axes_block, const T* points, const T* coupling, const T* q,
                  T* residual) const {
    T axes[3][3];
    jet::AxesOf<kFrame>(axes_block, kAxes, axes);
    T r[9] = {T(1), T(0), T(0), T(0), T(1), T(0), T(0), T(0), T(1)};
    T t[3] = {T(0), T(0), T(0)};
    for (int k = 0; k < kAxes; ++k) {
      const T angle = kCoupled ? (k == 0 ? q[0] : coupling[0] * q[0]) : q[k];
      const T* pk = kIntersecting ? points : points + 3 * k;
      T rk[9];
      jet::Rot(axes[k], angle, rk);
      // (R, t) * M_k = (R R_k, R (p_k - R_k p_k) + t)
      T u[3];
      for (int i = 0; i < 3; ++i)
        u[i] = pk[i] - (rk[3 * i] * pk[0] + rk[3 * i + 1] * pk[1] + rk[3 * i + 2] * pk[2]);
      T nt[3], nr[9];
      for (int i = 0; i < 3; ++i)
        nt[i] = r[3 * i] * u[0] + r[3 * i + 1] * u[1] + r[3 * i + 2] * u[2] + t[i];
      jet::Multiply(r, rk, nr);
      for (int i = 0; i < 9; ++i) r[i] = nr[i];
      for (int i = 0; i < 3; ++i) t[i] = nt[i];
    }
    jet::RotationResidual(r, measured, scale_r, residual);
    for (int i = 0; i < 3; ++i) {
      const T moved =
          r[3 * i] * centroid[0] + r[3 * i + 1] * centroid[1] + r[3 * i + 2] * centroid[2] + t[i];
      residual[3 + i] = scale_t * (moved - centroid[i] - displacement[i]);
    }
    return true;
  }
};

template <int kAxes, bool kFrame, bool kIntersecting, bool kCoupled>
ceres::CostFunction* MakeCost(const JointObservation& row, const Eigen::Vector3d& centroid) {
  using F = JointResidual<kAxes, kFrame, kIntersecting, kCoupled>;
  auto* f = new F{};
  RowMajor(row.rotation, f->measured);
  for (int i = 0; i < 3; ++i) {
    f->displacement[i] = row.displacement[i];
    f->centroid[i] = centroid[i];
  }
  f->scale_r = std::sqrt(row.w_r);
  f->scale_t = std::sqrt(row.w_t);
  constexpr int kAxesBlock = kFrame ? 4 : 3 * kAxes;
  constexpr int kPointsBlock = kIntersecting ? 3 : 3 * kAxes;
  constexpr int kDof = kCoupled ? 1 : kAxes;
  return new ceres::AutoDiffCostFunction<F, 6, kAxesBlock, kPointsBlock, 1, kDof>(f);
}

// The cost of one joint type, chosen by the type's properties (its entry in
// core/kinematics/joint_types/): its axes, whether they form a frame, meet, are coupled.
ceres::CostFunction* JointCost(JointType type, const JointObservation& row,
                               const Eigen::Vector3d& centroid) {
  const JointTypeInfo& t = InfoOf(type);
  const bool frame = t.parametrisation == AxisParametrisation::kOrthonormalFrame;
  if (t.axes == 1) return MakeCost<1, false, true, false>(row, centroid);
  if (t.coupled) return MakeCost<2, true, true, true>(row, centroid);
  if (t.axes == 2 && frame) {
    return t.intersecting ? MakeCost<2, true, true, false>(row, centroid)
                          : MakeCost<2, true, false, false>(row, centroid);
  }
  if (t.axes == 2) {
    return t.intersecting ? MakeCost<2, false, true, false>(row, centroid)
                          : MakeCost<2, false, false, false>(row, centroid);
  }
  // Three axes come as orthonormal frames only.
  return t.intersecting ? MakeCost<3, true, true, false>(row, centroid)
                        : MakeCost<3, true, false, false>(row, centroid);
}

// The parameter blocks of one joint - axes (a frame's quaternion, or unit vectors), points
// (one, or one per axis), the coupling - and the postures' angles after them, in one
// ParameterBuffer (solver_support.h: why one).
struct Blocks {
  JointType type;
  bool frame;
  ParameterBuffer buffer;
  double* axes = nullptr;
  double* points = nullptr;
  double* coupling = nullptr;
  const int axes_size, points_size;

  // The pointers point into `buffer`: not to be copied or moved.
  Blocks(const Blocks&) = delete;
  Blocks& operator=(const Blocks&) = delete;

  // Room for `angle_values` angles besides.
  Blocks(JointType t, const std::vector<Eigen::Vector3d>& directions,
         const std::vector<Eigen::Vector3d>& pts, double c, size_t angle_values)
      : type(t),
        frame(InfoOf(t).parametrisation == AxisParametrisation::kOrthonormalFrame),
        buffer(static_cast<size_t>(AxesSize(t) + PointsSize(t) + 1) + angle_values),
        axes_size(AxesSize(t)),
        points_size(PointsSize(t)) {
    std::vector<double> a, p;
    if (frame) {
      const std::array<double, 4> quaternion = FrameQuaternion(directions);
      a.assign(quaternion.begin(), quaternion.end());
    } else {
      for (const auto& d : directions) a.insert(a.end(), d.data(), d.data() + 3);
    }
    for (int k = 0; k < points_size / 3; ++k) p.insert(p.end(), pts[k].data(), pts[k].data() + 3);
    axes = buffer.Add(a);
    points = buffer.Add(p);
    coupling = buffer.Add(std::span<const double>(&c, 1));
  }

  // A frame's quaternion, or three values per unit axis.
  static int AxesSize(JointType t) {
    return InfoOf(t).parametrisation == AxisParametrisation::kOrthonormalFrame ? 4
                                                                               : 3 * InfoOf(t).axes;
  }
  // One point for intersecting axes, one per axis otherwise.
  static int PointsSize(JointType t) { return 3 * (InfoOf(t).intersecting ? 1 : InfoOf(t).axes); }

  void Add(ceres::Problem& problem) {
    problem.AddParameterBlock(axes, axes_size);
    problem.AddParameterBlock(points, points_size);
    problem.AddParameterBlock(coupling, 1);
    const int n = InfoOf(type).axes;
    if (frame) {
      problem.SetManifold(axes, new ceres::QuaternionManifold);
    } else if (n == 1) {
      problem.SetManifold(axes, new ceres::SphereManifold<3>);
    } else {
      problem.SetManifold(
          axes, new ceres::ProductManifold<ceres::SphereManifold<3>, ceres::SphereManifold<3>>);
    }
    if (!InfoOf(type).coupled) problem.SetParameterBlockConstant(coupling);
  }

  // One posture's angles, within half a turn (BoundAngles) once `problem` has them.
  double* AddAngles(const std::vector<double>& q) { return buffer.Add(q); }

  std::vector<Eigen::Vector3d> Directions() const {
    double a[3][3];
    const int n = InfoOf(type).axes;
    if (frame) {
      jet::AxesOf<true>(axes, n, a);
    } else {
      jet::AxesOf<false>(axes, n, a);
    }
    std::vector<Eigen::Vector3d> out;
    for (int k = 0; k < n; ++k) out.emplace_back(a[k][0], a[k][1], a[k][2]);
    return out;
  }

  std::vector<Eigen::Vector3d> Points() const {
    std::vector<Eigen::Vector3d> out;
    for (int k = 0; k < InfoOf(type).axes; ++k) {
      const size_t o = InfoOf(type).intersecting ? 0 : 3 * k;
      out.emplace_back(points[o], points[o + 1], points[o + 2]);
    }
    return out;
  }
};

}  // namespace

RotationFit RefineJointly(std::span<const JointObservation> rows,
                          const Eigen::Vector3d& child_centroid,
                          const Eigen::Vector3d& reference_point, JointType type, int skip,
                          const RotationFit& start, std::vector<Eigen::Vector3d>& points,
                          const RotationFitOptions& o, double* combined_cost) {
  RotationFit fit = start;
  size_t angle_values = 0;
  for (const std::vector<double>& q : fit.q) angle_values += q.size();
  Blocks blocks(type, start.axes, points, start.coupling, angle_values);
  ceres::Problem problem;
  blocks.Add(problem);
  double total_w_t = 0;
  std::vector<double*> angles(rows.size(), nullptr);
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (size_t j = 0; j < rows.size(); ++j) {
    if (static_cast<int>(j) == skip || fit.q[j].empty()) continue;
    angles[j] = blocks.AddAngles(fit.q[j]);
    problem.AddResidualBlock(JointCost(type, rows[j], child_centroid), nullptr, blocks.axes,
                             blocks.points, blocks.coupling, angles[j]);
    BoundAngles(problem, angles[j], static_cast<int>(fit.q[j].size()));
    ordering->AddElementToGroup(angles[j], 0);
    total_w_t += rows[j].w_t;
  }
  if (problem.NumResidualBlocks() == 0) {
    delete ordering;
    return fit;
  }
  // A vanishing pull of the points toward the joint: their places along their own axes
  // move nothing, and without it the normal equations are singular.
  const int n = blocks.points_size;
  Eigen::VectorXd reference(n);
  for (int i = 0; i < n; ++i) reference[i] = reference_point[i % 3];
  const Eigen::MatrixXd pull = Eigen::MatrixXd::Identity(n, n) * std::sqrt(1e-10 * total_w_t);
  problem.AddResidualBlock(new ceres::NormalPrior(pull, reference), nullptr, blocks.points);

  ceres::Solver::Options options = SolverOptions(o);
  ordering->AddElementToGroup(blocks.axes, 1);
  ordering->AddElementToGroup(blocks.points, 1);
  ordering->AddElementToGroup(blocks.coupling, 1);
  options.linear_solver_ordering.reset(ordering);
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);

  for (size_t j = 0; j < rows.size(); ++j)
    if (angles[j]) std::copy_n(angles[j], fit.q[j].size(), fit.q[j].begin());
  fit.axes = blocks.Directions();
  fit.coupling = *blocks.coupling;
  points = blocks.Points();
  fit.converged = summary.termination_type == ceres::CONVERGENCE;
  fit.iterations += static_cast<int>(summary.iterations.size());
  if (combined_cost) *combined_cost = 2.0 * summary.final_cost;
  return fit;
}

std::vector<double> FitAnglesJointly(const JointObservation& row,
                                     const Eigen::Vector3d& child_centroid, JointType type,
                                     const std::vector<Eigen::Vector3d>& axes,
                                     const std::vector<Eigen::Vector3d>& points, double coupling,
                                     const std::vector<double>& start,
                                     const RotationFitOptions& options) {
  const std::vector<double> q0 =
      start.empty() ? InitialAngles(row.rotation, type, axes, coupling) : start;
  Blocks blocks(type, axes, points, coupling, q0.size());
  ceres::Problem problem;
  blocks.Add(problem);
  double* q = blocks.AddAngles(q0);
  problem.AddResidualBlock(JointCost(type, row, child_centroid), nullptr, blocks.axes,
                           blocks.points, blocks.coupling, q);
  problem.SetParameterBlockConstant(blocks.axes);
  problem.SetParameterBlockConstant(blocks.points);
  problem.SetParameterBlockConstant(blocks.coupling);
  BoundAngles(problem, q, static_cast<int>(q0.size()));
  ceres::Solver::Options s = SolverOptions(options);
  s.linear_solver_type = ceres::DENSE_QR;
  ceres::Solver::Summary summary;
  ceres::Solve(s, &problem, &summary);
  return {q, q + q0.size()};
}

}  // namespace handkin
