#include "core/fitting/joint_fit.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <utility>

#include "core/fitting/joint_refinement.h"
#include "core/geometry/rotation.h"
#include "core/util/statistics.h"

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

JointCentroids CentroidsOf(const JointObservations& obs) {
  return {obs.parent_centroid, obs.child_centroid};
}

FittedMotion FitMotion(const JointObservations& obs, JointType type, int skip,
                       const RotationFitOptions& o, const JointFitOptions& jo,
                       const FittedMotion* warm, const RotationFit* shared = nullptr) {
  // A frame the rotations leave free (3ona) only the translations decide: such a type is
  // always refined jointly, from each start.
  const bool frame_from_translations = InfoOf(type).frame_from_translations;
  const bool refine = jo.refine_jointly || frame_from_translations;
  std::vector<FittedMotion> candidates;
  if (warm && refine) {
    candidates.push_back(*warm);
  } else if (frame_from_translations) {
    for (RotationFit& fit : FitRotationsFromEachStart(obs.rows, type, skip, o)) {
      FittedMotion m{std::move(fit), {}};
      m.points =
          FitAxisPositions(obs, type, m.rotation.axes, 0.0, m.rotation.q, skip, jo.positions);
      candidates.push_back(std::move(m));
    }
  } else {
    FittedMotion m;
    m.rotation =
        shared ? *shared : FitRotations(obs.rows, type, skip, o, warm ? &warm->rotation : nullptr);
    m.points = FitAxisPositions(obs, type, m.rotation.axes, m.rotation.coupling, m.rotation.q, skip,
                                jo.positions);
    if (!refine) return m;
    candidates.push_back(std::move(m));
  }
  // Several starts: each refined roughly, the best one then to the full tolerance. 20
  // iterations tell the starts apart as well as 50 did (the chosen start's cost within 1 % in
  // every joint of the fitting benchmark; 10 were not enough) at half the cost.
  RotationFitOptions rough = o;
  if (candidates.size() > 1) rough = {.max_iterations = 20, .tolerance = 1e-6};
  FittedMotion best;
  double best_cost = INFINITY;
  for (FittedMotion& m : candidates) {
    double cost = INFINITY;
    RotationFit refined = RefineJointly(obs.rows, CentroidsOf(obs), JointReferencePoint(obs), type,
                                        skip, m.rotation, m.points, rough, &cost);
    if (cost < best_cost) {
      best_cost = cost;
      best = {std::move(refined), m.points};
    }
  }
  if (candidates.size() > 1) {
    best.rotation = RefineJointly(obs.rows, CentroidsOf(obs), JointReferencePoint(obs), type, skip,
                                  best.rotation, best.points, o, &best_cost);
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

namespace {

constexpr int kMaxAxes = 3;
using Design3 = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 3 * kMaxAxes>;
using Square = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3 * kMaxAxes, 3 * kMaxAxes>;
using Unknowns = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3 * kMaxAxes, 1>;

// What the error of a posture's fitted angles does to eq. 13's normal equations, per unit of
// rotation variance (sigma_r^2 = 1 / w_r): `excess` = E[dA^T dA] (what it adds to A^T A) and
// `with_parent` = E[dA^T dt] for an error that is all the parent's (what it adds to A^T t).
// Both zero where the angles do not tell the axes apart (J^T J singular) or w_r is not finite.
struct AngleErrorMoments {
  Square excess;
  Unknowns with_parent;
};

// One posture's design matrix of eq. 13 at coordinates q - t_m - (P_n - I) c_d = A p, with
// A = I - P_n (eq. 14, intersecting axes) or [P_k-1 - P_k]_k (eq. 15, one point per axis) -
// and, when `moments` is given, what the error of the fitted angles does to it.
//
// A bone's rotational error delta turns it about its own centroid (registration estimates
// each bone's pose so), which in the parent's frame is R_r -> exp(delta) R_r (eq. 7) and, for
// the parent's error, t_r -> t_r + delta x (c_d + t_r - c_p): the child is turned about the
// parent's centroid (`lever` = c_d + t_r - c_p); the child's own error leaves t_r as it is.
// The angles of eq. 11 take delta's share along their axes: dq = (J^T J)^-1 J^T delta, J's
// columns the axes each coordinate turns about (w_k = P_k a_k, in the parent's frame), so with
// variance sigma_r^2 / 3 per component of delta, cov(dq) = sigma_r^2 / 3 (J^T J)^-1, and
// dA = sum_i dq_i dA/dq_i with dP_m/dq_i = [w_i]x P_m. `rotation` receives P_n.
Design3 Design(JointType type, const std::vector<Eigen::Vector3d>& directions, double coupling,
               const std::vector<double>& coordinates, double w_r, const Eigen::Vector3d& lever,
               AngleErrorMoments* moments, Eigen::Matrix3d* rotation) {
  const JointTypeInfo& info = InfoOf(type);
  const int n = info.axes;
  const std::vector<double> q = PerAxis(type, coupling, coordinates);
  std::array<Eigen::Matrix3d, kMaxAxes + 1> prefix;
  std::array<Eigen::Vector3d, kMaxAxes> turn_about;  // w_k
  prefix[0].setIdentity();
  for (int k = 0; k < n; ++k) {
    turn_about[k] = prefix[k] * directions[k];
    prefix[k + 1] = prefix[k] * Rot(directions[k], q[k]);
  }
  // A from the prefix products (or their derivatives): eq. 14 or eq. 15.
  const auto assemble = [&](const auto& p, const Eigen::Matrix3d& eye) {
    Design3 a(3, info.intersecting ? 3 : 3 * n);
    if (info.intersecting) {
      a = eye - p[n];
    } else {
      for (int k = 0; k < n; ++k) a.template block<3, 3>(0, 3 * k) = p[k] - p[k + 1];
    }
    return a;
  };
  const Design3 a = assemble(prefix, Eigen::Matrix3d::Identity());
  if (rotation) *rotation = prefix[n];
  if (!moments) return a;
  // Per coordinate: how much of each axis it turns, as PerAxis maps them (a coupled type's one
  // coordinate turns the second axis by `coupling` times the first) - written out here, since
  // PerAxis's vectors per row and coordinate cost a quarter of the whole fit's time.
  const int dof = static_cast<int>(coordinates.size());
  Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxAxes> jac(3, dof);
  std::array<Design3, kMaxAxes> d_design;
  for (int i = 0; i < dof; ++i) {
    Eigen::Vector3d w = Eigen::Vector3d::Zero();
    std::array<Eigen::Matrix3d, kMaxAxes + 1> d_prefix;
    d_prefix[0].setZero();
    for (int k = 0; k < n; ++k) {
      const double share = info.coupled ? (k == 0 ? 1.0 : coupling) : (k == i ? 1.0 : 0.0);
      w += share * turn_about[k];
      d_prefix[k + 1] = Skew(w) * prefix[k + 1];
    }
    jac.col(i) = w;
    d_design[i] = assemble(d_prefix, Eigen::Matrix3d::Zero());
  }
  moments->excess.setZero(a.cols(), a.cols());
  moments->with_parent.setZero(a.cols());
  const Square jtj = jac.transpose() * jac;
  if (!(std::isfinite(w_r) && w_r > 0) || jtj.determinant() < 1e-9) return a;
  const Square jtj_inv = jtj.inverse();
  const Square cov = jtj_inv / (3 * w_r);
  // E[dq_i delta] = sigma_r^2 / 3 (J (J^T J)^-1)_i, and dt = delta x lever = -[lever]x delta.
  const Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxAxes> with_delta =
      jac * jtj_inv / (3 * w_r);
  for (int i = 0; i < dof; ++i) {
    for (int l = 0; l < dof; ++l)
      moments->excess += cov(i, l) * d_design[i].transpose() * d_design[l];
    moments->with_parent -= d_design[i].transpose() * (Skew(lever) * with_delta.col(i));
  }
  return a;
}

}  // namespace

std::vector<Eigen::Vector3d> FitAxisPositions(const JointObservations& obs, JointType type,
                                              const std::vector<Eigen::Vector3d>& directions,
                                              double coupling,
                                              const std::vector<std::vector<double>>& angles,
                                              int skip, const AxisPositionOptions& o) {
  const JointTypeInfo& info = InfoOf(type);
  const int n = info.axes;
  const int unknowns = info.intersecting ? 3 : 3 * n;
  // Solved for y = p - c_d (c_d once per point), in which t_m = A y.
  Square normal = Square::Zero(unknowns, unknowns);
  Square excess = Square::Zero(unknowns, unknowns);
  Unknowns with_parent = Unknowns::Zero(unknowns);
  AngleErrorMoments row_moments;
  double rotation_chi = 0;  // sum of w_r angdist^2 over the rows
  int rows = 0;
  Unknowns rhs = Unknowns::Zero(unknowns);
  const Eigen::Vector3d& cd = obs.child_centroid;
  for (size_t j = 0; j < obs.rows.size(); ++j) {
    if (static_cast<int>(j) == skip || angles[j].empty()) continue;
    const JointObservation& row = obs.rows[j];
    Eigen::Matrix3d modelled;
    const Eigen::Vector3d lever = cd + row.displacement - obs.parent_centroid;
    const Design3 a = Design(type, directions, coupling, angles[j], row.w_r, lever,
                             o.correct_angle_error ? &row_moments : nullptr, &modelled);
    normal += row.w_t * a.transpose() * a;
    rhs += row.w_t * a.transpose() * row.displacement;
    if (o.correct_angle_error) {
      excess += row.w_t * row_moments.excess;
      with_parent += row.w_t * row.parent_share_r * row_moments.with_parent;
      const double angle = AngDist(modelled, row.rotation);
      rotation_chi += row.w_r * angle * angle;
      ++rows;
    }
  }
  // The angles' error is as large as the rotations' residuals say, not as the sigmas: eq. 12's
  // sigma_r may be a floor or registration's guess, and sets only each row's share. Each
  // residual keeps 3 - dof of a rotation error's components (each of variance sigma_r^2 / 3),
  // less (at most) the axes' own parameters. A three-axis joint's angles follow every
  // rotation and leave no residual to tell: uncorrected. Residuals far above the sigmas are
  // a type too simple for the joint, not noise: the scale is held to kMaxNoiseScale.
  constexpr double kMaxNoiseScale = 4;
  const int residual_components = (3 - info.dof) * rows - 2 * n - (info.coupled ? 1 : 0);
  const double noise_scale = residual_components > 0 && std::isfinite(rotation_chi)
                                 ? std::min(3 * rotation_chi / residual_components, kMaxNoiseScale)
                                 : 0.0;
  excess *= noise_scale;
  with_parent *= noise_scale;
  // What the data cannot see (a point's place along its own axis) is pinned to the joint's
  // reference point; the term is far too small to move anything the data do see.
  const Eigen::Vector3d j0 = JointReferencePoint(obs) - cd;
  const double lambda = 1e-9 * std::max(normal.trace() / unknowns, 1e-12) + 1e-15;
  for (int u = 0; u < unknowns; ++u) {
    normal(u, u) += lambda;
    rhs(u) += lambda * j0[u % 3];
  }
  if (o.correct_angle_error && noise_scale > 0) {
    // Corrected least squares, direction by direction in the data's own metric
    // (N = L L^T, L^-1 X L^-T = V diag(l) V^T): a direction may lose at most max_correction
    // of its information - where the angles' error is as large as their spread, the moments
    // say too little to correct by - while the others are corrected in full.
    const Eigen::LLT<Square> llt(normal);
    if (llt.info() == Eigen::Success) {
      const Square l = llt.matrixL();
      const Square l_inv =
          l.triangularView<Eigen::Lower>().solve(Square::Identity(unknowns, unknowns));
      const Eigen::SelfAdjointEigenSolver<Square> eig(l_inv * excess * l_inv.transpose());
      if (eig.info() == Eigen::Success && eig.eigenvalues().allFinite() &&
          with_parent.allFinite()) {
        Unknowns kept = eig.eigenvalues();  // the share of each direction's correction kept
        for (int u = 0; u < unknowns; ++u)
          kept(u) = kept(u) > o.max_correction ? o.max_correction / kept(u) : 1.0;
        const Square shrink =
            l * eig.eigenvectors() * kept.asDiagonal() * eig.eigenvectors().transpose() * l_inv;
        normal -= shrink * excess;
        normal = 0.5 * (normal + normal.transpose()).eval();
        // The parent's share of the rotations' error moves t_r with the angles: towards the
        // parent's centroid.
        rhs -= shrink * with_parent;
      }
    }
  }
  const Unknowns y = normal.ldlt().solve(rhs);
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k < n; ++k) {
    Eigen::Vector3d p = cd + (info.intersecting ? y.head<3>() : y.segment<3>(3 * k));
    // A point of its own (one axis, or one point per axis) slides along its axis unseen: put
    // it exactly at the foot of the perpendicular from the reference point, which the
    // vanishing term above reaches only to its rounding.
    if (!info.intersecting || n == 1) {
      const Eigen::Vector3d a = directions[static_cast<size_t>(k)].normalized();
      p -= a * a.dot(p - (j0 + cd));
    }
    points.push_back(p);
  }
  return points;
}

bool AxisPositionOptions::IsValid(std::string* why) const {
  if (!(max_correction >= 0 && max_correction < 1)) {
    *why = "the axis positions' max_correction must lie in [0, 1)";
    return false;
  }
  return true;
}

bool OutlierOptions::IsValid(std::string* why) const {
  if (!(factor >= 1 && min_rot_deg > 0 && min_trans_mm > 0 && max_fraction >= 0 &&
        max_fraction <= 0.5 && median_within >= 1 && median_slack >= 0)) {
    *why =
        "the outlier test needs factor >= 1, floors > 0, max_fraction in [0, 0.5] and "
        "median_within >= 1, median_slack >= 0";
    return false;
  }
  return true;
}

std::vector<size_t> InlierRows(const JointTypeFitResult& fit) {
  std::vector<size_t> rows;
  for (size_t j = 0; j < fit.postures.size(); ++j)
    if (fit.inlier.empty() || fit.inlier[j]) rows.push_back(j);
  return rows;
}

namespace {

// The angles that bring a fitted joint closest to one posture's pose (that posture not being
// in the fit): by rotation alone, or by rotation and translation where the type was so fitted.
std::vector<double> AnglesFor(const JointObservations& obs, size_t row, JointType type,
                              const FittedMotion& m, const std::vector<double>& start,
                              const JointFitOptions& o, const RotationFitOptions& ro) {
  if (o.refine_jointly || InfoOf(type).frame_from_translations)
    return FitAnglesJointly(obs.rows[row], CentroidsOf(obs), type, m.rotation.axes, m.points,
                            m.rotation.coupling, start, ro);
  return FitAngles(obs.rows[row].rotation, type, m.rotation.axes, m.rotation.coupling, start, ro);
}

// Non-finite values (an unconverged fit) count as the largest: they stand out, and they keep
// nth_element's order strict.
double Finite(double v) {
  return std::isfinite(v) ? v : std::numeric_limits<double>::max();
}

double Median(std::vector<double> v) {
  for (double& x : v) x = Finite(x);
  return Percentile(std::move(v), 0.5);
}

// The rows OutlierOptions leaves out, given every row's residuals, each with its reason.
std::vector<std::pair<size_t, std::string>> Outliers(const std::vector<double>& rot,
                                                     const std::vector<double>& trans,
                                                     const OutlierOptions& o) {
  const size_t cap = static_cast<size_t>(std::floor(o.max_fraction * rot.size() + 1e-9));
  if (!o.enabled || cap == 0) return {};
  const double med_r = Median(rot), med_t = Median(trans);
  const double thr_r = std::max(o.factor * med_r, o.min_rot_deg);
  const double thr_t = std::max(o.factor * med_t, o.min_trans_mm);
  std::vector<std::pair<double, size_t>> excess;  // how far over its threshold, row
  for (size_t j = 0; j < rot.size(); ++j) {
    const double e = std::max(Finite(rot[j]) / thr_r, Finite(trans[j]) / thr_t);
    if (e > 1) excess.push_back({e, j});
  }
  std::sort(excess.rbegin(), excess.rend());
  if (excess.size() > cap) excess.resize(cap);
  std::vector<std::pair<size_t, std::string>> out;
  for (const auto& [e, j] : excess) {
    out.push_back({j, rot[j] / thr_r >= trans[j] / thr_t
                          ? fmt::format("rotation {:.1f} deg > {:g} x median {:.2f} deg", rot[j],
                                        o.factor, med_r)
                          : fmt::format("translation {:.1f} mm > {:g} x median {:.2f} mm", trans[j],
                                        o.factor, med_t)});
  }
  std::sort(out.begin(), out.end());
  return out;
}

struct Residuals {
  std::vector<std::vector<double>> angles;
  std::vector<double> rot_deg, trans_mm;
};

// Every row's angles and residuals under a motion fitted to the rows `fitted` (row indices of
// `obs`, in order); the other rows' angles are found with the fitted axes, started where the
// rotation's own projection onto the axes puts them (an empty start: solver_support.h's
// InitialAngles), as for any posture.
Residuals ResidualsOf(const JointObservations& obs, JointType type, const FittedMotion& m,
                      const std::vector<size_t>& fitted, const JointFitOptions& o,
                      JointAxes* axes) {
  *axes = AxesOf(type, m.rotation.axes, m.points, m.rotation.coupling);
  Residuals r;
  r.angles.resize(obs.rows.size());
  for (size_t k = 0; k < fitted.size(); ++k) r.angles[fitted[k]] = m.rotation.q[k];
  for (size_t j = 0; j < obs.rows.size(); ++j) {
    if (std::find(fitted.begin(), fitted.end(), j) == fitted.end())
      r.angles[j] = AnglesFor(obs, j, type, m, {}, o, o.rotation);
    const Errors e = ErrorsOf(*axes, obs.rows[j], r.angles[j], obs.child_centroid);
    r.rot_deg.push_back(e.rot_deg);
    r.trans_mm.push_back(e.trans_mm);
  }
  return r;
}

Discrepancy DiscrepancyOf(const JointObservations& obs, const std::vector<size_t>& rows,
                          const std::vector<double>& rot, const std::vector<double>& trans) {
  Discrepancy d;
  double wr = 0, wt = 0;
  for (size_t j : rows) {
    d.rot_mean_deg += obs.rows[j].w_r * rot[j];
    d.trans_mean_mm += obs.rows[j].w_t * trans[j];
    d.rot_max_deg = std::max(d.rot_max_deg, rot[j]);
    d.trans_max_mm = std::max(d.trans_max_mm, trans[j]);
    wr += obs.rows[j].w_r;
    wt += obs.rows[j].w_t;
  }
  d.rot_mean_deg /= wr;
  d.trans_mean_mm /= wt;
  return d;
}

// A posture's residual as -2 ln of its likelihood: eq. 5's sigma_r is the RMS of the whole
// rotation error (w_r = 1 / sigma_r^2, eq. 12), so each of its three components has variance
// sigma_r^2 / 3 and the rotational term is 3 w_r theta^2 (theta in radians); the same for the
// displacement (eq. 16), whose variance also takes the parent's rotational error over the
// lever between the two centroids, which eq. 8's displacement inherits: 2/3 sigma_rp^2 lever^2
// per the whole, with sigma_rp^2 taken as half of 1 / w_r (the two bones alike).
double Score(const JointObservation& row, double lever_mm, double rot_deg, double trans_mm) {
  const double theta = DegToRad(Finite(rot_deg)), d = Finite(trans_mm);
  const double var_t = 1 / row.w_t + lever_mm * lever_mm / (3 * row.w_r);
  return 3 * (row.w_r * theta * theta + d * d / var_t);
}

// Leave each row of `obs` out in turn: refit (from the full fit) without it, then move the
// bone as close as the refitted joint allows to the left-out pose.
Discrepancy LeaveEachOut(const JointObservations& obs, JointType type, const FittedMotion& full,
                         const JointFitOptions& o) {
  std::vector<double> rot, trans;
  for (size_t j = 0; j < obs.rows.size(); ++j) {
    const FittedMotion left = FitMotion(obs, type, static_cast<int>(j), o.loocv_rotation, o, &full);
    const JointAxes axes = AxesOf(type, left.rotation.axes, left.points, left.rotation.coupling);
    const std::vector<double> q =
        AnglesFor(obs, j, type, left, full.rotation.q[j], o, o.loocv_rotation);
    const Errors e = ErrorsOf(axes, obs.rows[j], q, obs.child_centroid);
    rot.push_back(e.rot_deg);
    trans.push_back(e.trans_mm);
  }
  std::vector<size_t> all(obs.rows.size());
  std::iota(all.begin(), all.end(), size_t{0});
  return DiscrepancyOf(obs, all, rot, trans);
}

// The rows of `obs` that `leave_out` keeps, and per row the entry that names its posture.
struct Kept {
  std::vector<size_t> rows;
  std::vector<const LeftOutPosture*> given;
  JointObservations inliers;
};

Kept KeptRows(const JointObservations& obs, const std::vector<LeftOutPosture>& leave_out) {
  Kept k;
  k.given.assign(obs.rows.size(), nullptr);
  for (size_t j = 0; j < obs.rows.size(); ++j) {
    for (const LeftOutPosture& p : leave_out)
      if (p.posture == obs.rows[j].posture) k.given[j] = &p;
    if (!k.given[j]) k.rows.push_back(j);
  }
  k.inliers = k.rows.size() == obs.rows.size() ? obs : SelectRows(obs, k.rows);
  return k;
}

// A type's result before any fit: its joint, type and the observations' postures.
JointTypeFitResult Unfitted(const JointObservations& obs, JointType type) {
  JointTypeFitResult r;
  r.joint = obs.joint;
  r.type = type;
  for (const auto& row : obs.rows) r.postures.push_back(row.posture);
  return r;
}

// The result of a motion fitted to the rows `k` keeps: every row's angles and residuals,
// the left-out rows named, the discrepancies and the likelihood score of the kept ones.
JointTypeFitResult ResultOf(const JointObservations& obs, JointType type, const JointFitOptions& o,
                            const Kept& k, const FittedMotion& fit) {
  JointTypeFitResult r = Unfitted(obs, type);
  const Residuals res = ResidualsOf(obs, type, fit, k.rows, o, &r.axes);
  r.cost = fit.rotation.cost;
  r.converged = fit.rotation.converged;
  r.angles = res.angles;
  r.rot_error_deg = res.rot_deg;
  r.trans_error_mm = res.trans_mm;
  r.inlier.assign(obs.rows.size(), true);
  for (size_t j = 0; j < obs.rows.size(); ++j) {
    if (!k.given[j]) continue;
    r.inlier[j] = false;
    r.left_out.push_back(
        {obs.rows[j].posture, res.rot_deg[j], res.trans_mm[j], k.given[j]->reason});
  }
  r.discrepancy = DiscrepancyOf(obs, k.rows, res.rot_deg, res.trans_mm);
  const double lever = (obs.child_centroid - obs.parent_centroid).norm();
  for (size_t j : k.rows)
    r.chi_square += Score(obs.rows[j], lever, res.rot_deg[j], res.trans_mm[j]);
  if (o.loocv) CrossValidate(obs, r, o);
  return r;
}

// FitJointType, with eq. 11's solution for the kept rows given when another type with the
// same rotation model has found it.
JointTypeFitResult FitKept(const JointObservations& obs, JointType type, const JointFitOptions& o,
                           const Kept& k, const RotationFit* shared) {
  if (obs.rows.empty() || k.rows.empty()) return Unfitted(obs, type);
  return ResultOf(obs, type, o, k, FitMotion(k.inliers, type, -1, o.rotation, o, nullptr, shared));
}

// A fit's axes, points and kept rows' angles, as FitMotion left them.
FittedMotion MotionOf(const JointTypeFitResult& fit, const std::vector<size_t>& kept) {
  FittedMotion m;
  for (const JointAxis& a : fit.axes.axes) {
    m.rotation.axes.push_back(a.direction);
    m.points.push_back(a.point);
  }
  m.rotation.coupling = fit.axes.coupling;
  for (size_t j : kept) m.rotation.q.push_back(fit.angles[j]);
  return m;
}

}  // namespace

bool SameRotationModel(JointType a, JointType b) {
  const JointTypeInfo &x = InfoOf(a), &y = InfoOf(b);
  return x.axes == y.axes && x.orthogonal == y.orthogonal && x.coupled == y.coupled &&
         x.parametrisation == y.parametrisation && x.starts == y.starts &&
         !x.frame_from_translations && !y.frame_from_translations;
}

std::vector<std::vector<JointType>> RotationModelGroups() {
  std::vector<std::vector<JointType>> groups;
  for (const JointTypeInfo* info : AllJointTypes()) {
    auto same = std::find_if(groups.begin(), groups.end(), [&](const auto& g) {
      return SameRotationModel(g.front(), info->type);
    });
    if (same == groups.end()) {
      groups.push_back({info->type});
    } else {
      same->push_back(info->type);
    }
  }
  return groups;
}

JointTypeFitResult FitJointType(const JointObservations& obs, JointType type,
                                const JointFitOptions& o,
                                const std::vector<LeftOutPosture>& leave_out) {
  return FitKept(obs, type, o, KeptRows(obs, leave_out), nullptr);
}

std::vector<JointTypeFitResult> FitJointTypes(const JointObservations& obs,
                                              std::span<const JointType> types,
                                              const JointFitOptions& o,
                                              const std::vector<LeftOutPosture>& leave_out) {
  const Kept k = KeptRows(obs, leave_out);
  std::optional<RotationFit> shared;
  if (types.size() > 1 && !k.rows.empty())
    shared = FitRotations(k.inliers.rows, types.front(), -1, o.rotation);
  std::vector<JointTypeFitResult> out;
  for (JointType t : types) {
    const bool alike = shared && SameRotationModel(types.front(), t);
    out.push_back(FitKept(obs, t, o, k, alike ? &*shared : nullptr));
  }
  return out;
}

void CrossValidate(const JointObservations& obs, JointTypeFitResult& fit,
                   const JointFitOptions& o) {
  const std::vector<size_t> kept = InlierRows(fit);
  if (kept.size() < 3 || fit.angles.size() != obs.rows.size()) return;
  const JointObservations inliers = kept.size() == obs.rows.size() ? obs : SelectRows(obs, kept);
  fit.loocv = LeaveEachOut(inliers, fit.type, MotionOf(fit, kept), o);
}

JointTypeFitResult RefineJointType(const JointObservations& obs, const JointTypeFitResult& fit,
                                   const JointFitOptions& o) {
  const Kept k = KeptRows(obs, fit.left_out);
  if (k.rows.empty() || fit.angles.size() != obs.rows.size()) return fit;
  JointFitOptions refine = o;
  refine.refine_jointly = true;
  refine.loocv = false;
  const FittedMotion start = MotionOf(fit, k.rows);
  JointTypeFitResult r = ResultOf(obs, fit.type, refine, k,
                                  FitMotion(k.inliers, fit.type, -1, o.rotation, refine, &start));
  r.loocv = fit.loocv;
  return r;
}

std::optional<std::vector<LeftOutPosture>> NextOutliers(
    const std::vector<JointTypeFitResult>& candidates, const OutlierOptions& o) {
  if (candidates.empty() || candidates[0].postures.empty()) return std::nullopt;
  // The type that explains the joint: the simplest (JointType order) whose median residual,
  // each residual measured against the floors, is within `median_within` of the least one. A
  // wrong type raises the median for most postures, a bad pose one residual; a richer type
  // than the joint needs lowers the median a little by following the noise, and may follow a
  // bad pose too (a small bone's rotation error about its centroid is a small translation).
  const auto median_of = [&o](const JointTypeFitResult& c) {
    std::vector<double> v;
    for (size_t j = 0; j < c.rot_error_deg.size(); ++j)
      v.push_back(std::max(c.rot_error_deg[j] / std::max(o.min_rot_deg, 1e-9),
                           c.trans_error_mm[j] / std::max(o.min_trans_mm, 1e-9)));
    return Median(v);
  };
  std::vector<double> medians;
  double least = INFINITY;
  for (const JointTypeFitResult& c : candidates) {
    const bool fitted = !c.postures.empty() && c.rot_error_deg.size() == c.postures.size();
    medians.push_back(fitted ? median_of(c) : INFINITY);
    least = std::min(least, medians.back());
  }
  if (!std::isfinite(least)) return std::nullopt;
  const JointTypeFitResult* best = nullptr;
  for (size_t t = 0; t < candidates.size() && !best; ++t)
    if (medians[t] <= o.median_within * least + o.median_slack) best = &candidates[t];
  std::vector<LeftOutPosture> next;
  for (const auto& [j, why] : Outliers(best->rot_error_deg, best->trans_error_mm, o)) {
    next.push_back({best->postures[j], best->rot_error_deg[j], best->trans_error_mm[j],
                    fmt::format("{} ({})", why, NameOf(best->type))});
  }
  const std::vector<LeftOutPosture>& current = best->left_out;
  const bool same = next.size() == current.size() &&
                    std::equal(next.begin(), next.end(), current.begin(),
                               [](const auto& a, const auto& b) { return a.posture == b.posture; });
  if (same) return std::nullopt;
  return next;
}

std::vector<JointTypeFitResult> FitEveryType(const JointObservations& obs,
                                             const JointFitOptions& o) {
  std::vector<LeftOutPosture> leave_out;
  std::vector<JointTypeFitResult> out;
  JointFitOptions round_options = o;
  round_options.loocv = false;  // once, after the last round
  for (int round = 0; round < 3; ++round) {
    out.assign(kJointTypeCount, {});
    for (const std::vector<JointType>& group : RotationModelGroups()) {
      std::vector<JointTypeFitResult> fits = FitJointTypes(obs, group, round_options, leave_out);
      for (JointTypeFitResult& f : fits) out[static_cast<size_t>(f.type)] = std::move(f);
    }
    if (!o.outliers.enabled || round == 2) break;
    std::optional<std::vector<LeftOutPosture>> next = NextOutliers(out, o.outliers);
    if (!next) break;
    leave_out = std::move(*next);
  }
  if (o.loocv)
    for (JointTypeFitResult& f : out) CrossValidate(obs, f, o);
  return out;
}

}  // namespace handkin
