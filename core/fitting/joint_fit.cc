#include "core/fitting/joint_fit.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "core/fitting/joint_refinement.h"
#include "core/geometry/rotation.h"

namespace handkin {
namespace {

// The angle about each axis for a posture's coordinates.
std::vector<double> PerAxis(JointType type, double coupling, const std::vector<double>& q) {
  if (InfoOf(type).coupled) return {q[0], coupling * q[0]};
  return q;
}

struct Errors {
  double rot_deg, trans_mm;
};

Errors ErrorsOf(const JointAxes& axes, const JointObservation& row, const std::vector<double>& q,
                const Eigen::Vector3d& child_centroid) {
  const RigidTransform m = axes.Motion(q);
  return {RadToDeg(AngDist(m.rotation, row.rotation)),
          (m.CentroidDisplacement(child_centroid) - row.displacement).norm()};
}

JointAxes AxesOf(JointType type, const std::vector<Eigen::Vector3d>& directions,
                 const std::vector<Eigen::Vector3d>& points, double coupling) {
  JointAxes a;
  a.type = type;
  a.coupling = InfoOf(type).coupled ? coupling : 0.0;
  for (size_t k = 0; k < directions.size(); ++k) a.axes.push_back({directions[k], points[k]});
  return a;
}

// Axes, angles and axis positions fitted to all rows but `skip`; warm-started from `warm`
// (a full-data fit) when given.
struct FittedMotion {
  RotationFit rotation;
  std::vector<Eigen::Vector3d> points;
};

FittedMotion FitMotion(const JointObservations& obs, JointType type, int skip,
                       const RotationFitOptions& o, bool refine, const FittedMotion* warm) {
  // A frame the rotations leave free (3ona) only the translations decide: such a type is
  // always refined jointly, from each start.
  const bool frame_from_translations = InfoOf(type).frame_from_translations;
  refine = refine || frame_from_translations;
  std::vector<FittedMotion> candidates;
  if (warm && refine) {
    candidates.push_back(*warm);
  } else if (frame_from_translations) {
    for (RotationFit& fit : FitRotationsFromEachStart(obs.rows, type, skip, o)) {
      FittedMotion m{std::move(fit), {}};
      m.points = FitAxisPositions(obs, type, m.rotation.axes, 0.0, m.rotation.q, skip);
      candidates.push_back(std::move(m));
    }
  } else {
    FittedMotion m;
    m.rotation = FitRotations(obs.rows, type, skip, o, warm ? &warm->rotation : nullptr);
    m.points =
        FitAxisPositions(obs, type, m.rotation.axes, m.rotation.coupling, m.rotation.q, skip);
    if (!refine) return m;
    candidates.push_back(std::move(m));
  }
  // Several starts: each refined roughly, the best one then to the full tolerance.
  RotationFitOptions rough = o;
  if (candidates.size() > 1) rough = {.max_iterations = 50, .tolerance = 1e-6};
  FittedMotion best;
  double best_cost = INFINITY;
  for (FittedMotion& m : candidates) {
    double cost = INFINITY;
    RotationFit refined = RefineJointly(obs.rows, obs.child_centroid, JointReferencePoint(obs),
                                        type, skip, m.rotation, m.points, rough, &cost);
    if (cost < best_cost) {
      best_cost = cost;
      best = {std::move(refined), m.points};
    }
  }
  if (candidates.size() > 1) {
    best.rotation = RefineJointly(obs.rows, obs.child_centroid, JointReferencePoint(obs), type,
                                  skip, best.rotation, best.points, o, &best_cost);
  }
  // Report eq. 11's cost of the refined axes, as for the two-stage fit.
  best.rotation.cost = 0;
  const JointAxes axes = AxesOf(type, best.rotation.axes, best.points, best.rotation.coupling);
  for (size_t j = 0; j < obs.rows.size(); ++j) {
    if (static_cast<int>(j) == skip || best.rotation.q[j].empty()) continue;
    const double d = AngDist(axes.Rotation(best.rotation.q[j]), obs.rows[j].rotation);
    best.rotation.cost += obs.rows[j].w_r * d * d;
  }
  return best;
}

}  // namespace

Eigen::Vector3d JointReferencePoint(const JointObservations& obs) {
  return 0.5 * (obs.parent_centroid + obs.child_centroid);
}

std::vector<Eigen::Vector3d> FitAxisPositions(const JointObservations& obs, JointType type,
                                              const std::vector<Eigen::Vector3d>& directions,
                                              double coupling,
                                              const std::vector<std::vector<double>>& angles,
                                              int skip) {
  const JointTypeInfo& info = InfoOf(type);
  const int n = info.axes;
  const int unknowns = info.intersecting ? 3 : 3 * n;
  Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(unknowns, unknowns);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(unknowns);
  const Eigen::Vector3d& cd = obs.child_centroid;
  for (size_t j = 0; j < obs.rows.size(); ++j) {
    if (static_cast<int>(j) == skip || angles[j].empty()) continue;
    const std::vector<double> q = PerAxis(type, coupling, angles[j]);
    std::vector<Eigen::Matrix3d> prefix = {Eigen::Matrix3d::Identity()};
    for (int k = 0; k < n; ++k) prefix.push_back(prefix.back() * Rot(directions[k], q[k]));
    const Eigen::Matrix3d& rn = prefix.back();
    // t_m = (P_n - I) c_d + A p: eq. 14 with A = I - P_n, eq. 15 with A = [P_k-1 - P_k]_k.
    const Eigen::Vector3d b = obs.rows[j].displacement - (rn - Eigen::Matrix3d::Identity()) * cd;
    Eigen::MatrixXd a(3, unknowns);
    if (info.intersecting) {
      a = Eigen::Matrix3d::Identity() - rn;
    } else {
      for (int k = 0; k < n; ++k) a.block<3, 3>(0, 3 * k) = prefix[k] - prefix[k + 1];
    }
    normal += obs.rows[j].w_t * a.transpose() * a;
    rhs += obs.rows[j].w_t * a.transpose() * b;
  }
  // What the data cannot see (a point's place along its own axis) is pinned to the joint's
  // reference point; the term is far too small to move anything the data do see.
  const Eigen::Vector3d j0 = JointReferencePoint(obs);
  const double lambda = 1e-9 * std::max(normal.trace() / unknowns, 1e-12) + 1e-15;
  for (int u = 0; u < unknowns; ++u) {
    normal(u, u) += lambda;
    rhs(u) += lambda * j0[u % 3];
  }
  const Eigen::VectorXd p = normal.ldlt().solve(rhs);
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < n; ++k)
    points.push_back(info.intersecting ? p.head<3>() : p.segment<3>(3 * k));
  return points;
}

JointTypeFitResult FitJointType(const JointObservations& obs, JointType type,
                                const JointFitOptions& o) {
  JointTypeFitResult r;
  r.joint = obs.joint;
  r.type = type;
  for (const auto& row : obs.rows) r.postures.push_back(row.posture);
  if (obs.rows.empty()) return r;

  const FittedMotion full = FitMotion(obs, type, -1, o.rotation, o.refine_jointly, nullptr);
  const RotationFit& rot = full.rotation;
  r.cost = rot.cost;
  r.converged = rot.converged;
  r.angles = rot.q;
  r.axes = AxesOf(type, rot.axes, full.points, rot.coupling);

  double wr = 0, wt = 0;
  for (size_t j = 0; j < obs.rows.size(); ++j) {
    const Errors e = ErrorsOf(r.axes, obs.rows[j], r.angles[j], obs.child_centroid);
    r.rot_error_deg.push_back(e.rot_deg);
    r.trans_error_mm.push_back(e.trans_mm);
    r.discrepancy.rot_mean_deg += obs.rows[j].w_r * e.rot_deg;
    r.discrepancy.trans_mean_mm += obs.rows[j].w_t * e.trans_mm;
    r.discrepancy.rot_max_deg = std::max(r.discrepancy.rot_max_deg, e.rot_deg);
    r.discrepancy.trans_max_mm = std::max(r.discrepancy.trans_max_mm, e.trans_mm);
    wr += obs.rows[j].w_r;
    wt += obs.rows[j].w_t;
  }
  r.discrepancy.rot_mean_deg /= wr;
  r.discrepancy.trans_mean_mm /= wt;

  if (!o.loocv || obs.rows.size() < 3) return r;
  // Leave each posture out: refit (from the full fit) without it, then move the bone as close
  // as the refitted joint allows to the left-out pose.
  Discrepancy cv;
  for (size_t j = 0; j < obs.rows.size(); ++j) {
    const FittedMotion left =
        FitMotion(obs, type, static_cast<int>(j), o.loocv_rotation, o.refine_jointly, &full);
    const JointAxes axes = AxesOf(type, left.rotation.axes, left.points, left.rotation.coupling);
    const std::vector<double> q =
        o.refine_jointly || InfoOf(type).frame_from_translations
            ? FitAnglesJointly(obs.rows[j], obs.child_centroid, type, left.rotation.axes,
                               left.points, left.rotation.coupling, rot.q[j], o.loocv_rotation)
            : FitAngles(obs.rows[j].rotation, type, left.rotation.axes, left.rotation.coupling,
                        rot.q[j], o.loocv_rotation);
    const Errors e = ErrorsOf(axes, obs.rows[j], q, obs.child_centroid);
    cv.rot_mean_deg += obs.rows[j].w_r * e.rot_deg;
    cv.trans_mean_mm += obs.rows[j].w_t * e.trans_mm;
    cv.rot_max_deg = std::max(cv.rot_max_deg, e.rot_deg);
    cv.trans_max_mm = std::max(cv.trans_max_mm, e.trans_mm);
  }
  cv.rot_mean_deg /= wr;
  cv.trans_mean_mm /= wt;
  r.loocv = cv;
  return r;
}

}  // namespace handkin
