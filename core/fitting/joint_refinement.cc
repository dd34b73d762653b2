#include "core/fitting/joint_refinement.h"

#include <ceres/ceres.h>
#include <ceres/normal_prior.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>

#include "core/fitting/rotation_jet.h"
#include "core/fitting/solver_support.h"
#include "core/geometry/rotation.h"

namespace handkin {
namespace {

using fitting_internal::BoundAngles;
using fitting_internal::FrameQuaternion;
using fitting_internal::InitialAngles;
using fitting_internal::ParameterBuffer;
using fitting_internal::RowMajor;
using fitting_internal::SolverOptions;

using Matrix6 = Eigen::Matrix<double, 6, 6>;

// One posture's residual for a joint type with kAxes axes: the rotation vector of R_m^T R_r
// (3) and the centroid displacement error t_m - t_r (3), together multiplied by `whitening`
// (lower triangular, row-major). The chain is eq. 15's, x' = M_1 M_2 ... M_n x with
// M_k x = R_k (x - p_k) + p_k; intersecting types share one point.
template <int kAxes, bool kFrame, bool kIntersecting, bool kCoupled>
struct JointResidual {
  double measured[9];
  double displacement[3];
  double centroid[3];
  double whitening[36];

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
    T raw[6];
    jet::RotationResidual(r, measured, 1.0, raw);
    for (int i = 0; i < 3; ++i) {
      const T moved =
          r[3 * i] * centroid[0] + r[3 * i + 1] * centroid[1] + r[3 * i + 2] * centroid[2] + t[i];
      raw[3 + i] = moved - centroid[i] - displacement[i];
    }
    for (int i = 0; i < 6; ++i) {
      residual[i] = T(0);
      for (int k = 0; k <= i; ++k) residual[i] += whitening[6 * i + k] * raw[k];
    }
    return true;
  }
};

// W with W^T W = Cov^-1 / 3 for one posture's residual (rho_r, rho_t), so that its squared
// norm is in eq. 11's units (w_r theta^2 for a rotation alone). The error of the proximal
// bone's rotation, delta (variance parent_share_r / w_r, in its frame), turns the measured
// relative rotation by -delta and moves the child's centroid, as eq. 8 expresses it, by
// -delta x v about the proximal centroid (v: the moved child centroid from there). So
//   rho_r = -R_r^T delta + (the distal bone's error),  rho_t = delta x v + (translation error),
// and the two residuals are correlated; eq. 16's weights alone (the diagonal, used where
// this covariance is not positive definite) leave the lever out and treat them as
// independent, which draws a hinge's axis towards the noise of the proximal bone.
Matrix6 Whitening(const JointObservation& row, const Eigen::Vector3d& child_centroid,
                  const Eigen::Vector3d& parent_centroid) {
  Matrix6 w = Matrix6::Zero();
  w.diagonal() << Eigen::Vector3d::Constant(std::sqrt(row.w_r)),
      Eigen::Vector3d::Constant(std::sqrt(row.w_t));
  const double s_r = 1.0 / (3 * row.w_r), s_p = row.parent_share_r * s_r;
  const Eigen::Matrix3d vx = Skew(child_centroid + row.displacement - parent_centroid);
  Matrix6 cov;
  cov.block<3, 3>(0, 0) = s_r * Eigen::Matrix3d::Identity();
  cov.block<3, 3>(3, 3) = s_p * vx * vx.transpose() + Eigen::Matrix3d::Identity() / (3 * row.w_t);
  cov.block<3, 3>(0, 3) = -s_p * row.rotation.transpose() * vx;
  cov.block<3, 3>(3, 0) = cov.block<3, 3>(0, 3).transpose();
  if (!cov.allFinite()) return w;
  const Eigen::LLT<Matrix6> llt(cov);
  if (llt.info() != Eigen::Success) return w;
  const Matrix6 whitened = llt.matrixL().solve(Matrix6::Identity()) / std::sqrt(3.0);
  return whitened.allFinite() ? whitened : w;
}

template <int kAxes, bool kFrame, bool kIntersecting, bool kCoupled>
ceres::CostFunction* MakeCost(const JointObservation& row, const JointCentroids& c) {
  using F = JointResidual<kAxes, kFrame, kIntersecting, kCoupled>;
  auto* f = new F{};
  RowMajor(row.rotation, f->measured);
  const Matrix6 w = Whitening(row, c.child, c.parent);
  for (int i = 0; i < 36; ++i) f->whitening[i] = w(i / 6, i % 6);
  for (int i = 0; i < 3; ++i) {
    f->displacement[i] = row.displacement[i];
    f->centroid[i] = c.child[i];
  }
  constexpr int kAxesBlock = kFrame ? 4 : 3 * kAxes;
  constexpr int kPointsBlock = kIntersecting ? 3 : 3 * kAxes;
  constexpr int kDof = kCoupled ? 1 : kAxes;
  return new ceres::AutoDiffCostFunction<F, 6, kAxesBlock, kPointsBlock, 1, kDof>(f);
}

// The cost of one joint type, chosen by the type's properties (its entry in
// core/kinematics/joint_types/): its axes, whether they form a frame, meet, are coupled.
ceres::CostFunction* JointCost(JointType type, const JointObservation& row,
                               const JointCentroids& centroids) {
  const JointTypeInfo& t = InfoOf(type);
  const bool frame = t.parametrisation == AxisParametrisation::kOrthonormalFrame;
  if (t.axes == 1) return MakeCost<1, false, true, false>(row, centroids);
  if (t.coupled) return MakeCost<2, true, true, true>(row, centroids);
  if (t.axes == 2 && frame) {
    return t.intersecting ? MakeCost<2, true, true, false>(row, centroids)
                          : MakeCost<2, true, false, false>(row, centroids);
  }
  if (t.axes == 2) {
    return t.intersecting ? MakeCost<2, false, true, false>(row, centroids)
                          : MakeCost<2, false, false, false>(row, centroids);
  }
  // Three axes come as orthonormal frames only.
  return t.intersecting ? MakeCost<3, true, true, false>(row, centroids)
                        : MakeCost<3, true, false, false>(row, centroids);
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

RotationFit RefineJointly(std::span<const JointObservation> rows, const JointCentroids& centroids,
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
    problem.AddResidualBlock(JointCost(type, rows[j], centroids), nullptr, blocks.axes,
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

std::vector<double> FitAnglesJointly(const JointObservation& row, const JointCentroids& centroids,
                                     JointType type, const std::vector<Eigen::Vector3d>& axes,
                                     const std::vector<Eigen::Vector3d>& points, double coupling,
                                     const std::vector<double>& start,
                                     const RotationFitOptions& options) {
  const std::vector<double> q0 =
      start.empty() ? InitialAngles(row.rotation, type, axes, coupling) : start;
  Blocks blocks(type, axes, points, coupling, q0.size());
  ceres::Problem problem;
  blocks.Add(problem);
  double* q = blocks.AddAngles(q0);
  problem.AddResidualBlock(JointCost(type, row, centroids), nullptr, blocks.axes, blocks.points,
                           blocks.coupling, q);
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
