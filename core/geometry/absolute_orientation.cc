#include "core/geometry/absolute_orientation.h"

#include <Eigen/Eigenvalues>
#include <cmath>

#include "core/geometry/rotation.h"

namespace handkin {
namespace {

// Rotation taking unit vector a onto unit vector b by the shortest arc.
Eigen::Matrix3d AlignVectors(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d axis = a.cross(b);
  const double s = axis.norm();
  const double c = a.dot(b);
  if (s < 1e-15) {
    if (c > 0) return Eigen::Matrix3d::Identity();
    // Opposite: a half turn about any axis perpendicular to a.
    Eigen::Vector3d perp = a.unitOrthogonal();
    return Rot(perp, M_PI);
  }
  const double h = std::hypot(s, c);  // 1 for unit a and b, up to rounding
  return RotFromCosSin(axis / s, c / h, s / h);
}

}  // namespace

std::optional<RigidTransform> AlignThreePoints(const std::array<Eigen::Vector3d, 3>& x,
                                               const std::array<Eigen::Vector3d, 3>& y) {
  const Eigen::Vector3d cx = (x[0] + x[1] + x[2]) / 3.0;
  const Eigen::Vector3d cy = (y[0] + y[1] + y[2]) / 3.0;
  const Eigen::Vector3d nx = (x[1] - x[0]).cross(x[2] - x[0]);
  const Eigen::Vector3d ny = (y[1] - y[0]).cross(y[2] - y[0]);
  const double nx_norm = nx.norm();
  const double ny_norm = ny.norm();
  // Degenerate relative to the triangle's size: twice the area below 1e-9 of the squared
  // longest side means the points are collinear to working precision.
  const double scale_x = std::max(
      {(x[1] - x[0]).squaredNorm(), (x[2] - x[0]).squaredNorm(), (x[2] - x[1]).squaredNorm()});
  const double scale_y = std::max(
      {(y[1] - y[0]).squaredNorm(), (y[2] - y[0]).squaredNorm(), (y[2] - y[1]).squaredNorm()});
  if (!(nx_norm > 1e-9 * scale_x) || !(ny_norm > 1e-9 * scale_y)) return std::nullopt;

  const Eigen::Vector3d ux = nx / nx_norm;
  const Eigen::Vector3d uy = ny / ny_norm;
  const Eigen::Matrix3d r_plane = AlignVectors(ux, uy);

  // In-plane rotation about uy: maximise sum_i y_i . R(theta) x'_i, where x'_i are the
  // centred, plane-aligned x points; C = sum y.x', S = sum (x' x y).uy, theta = atan2(S, C).
  double c = 0.0;
  double s = 0.0;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d xp = r_plane * (x[i] - cx);
    const Eigen::Vector3d yc = y[i] - cy;
    c += yc.dot(xp);
    s += xp.cross(yc).dot(uy);
  }
  // theta = atan2(s, c), taken by its cosine and sine: this runs for every hypothesis.
  const double h = std::hypot(s, c);
  const Eigen::Matrix3d r =
      (h > 0 ? RotFromCosSin(uy, c / h, s / h) : Eigen::Matrix3d::Identity()) * r_plane;
  return RigidTransform{r, cy - r * cx};
}

std::optional<RigidTransform> AlignPoints(std::span<const Eigen::Vector3d> x,
                                          std::span<const Eigen::Vector3d> y,
                                          std::span<const double> weights) {
  const size_t n = x.size();
  if (n < 3 || y.size() != n || (!weights.empty() && weights.size() != n)) return std::nullopt;
  auto w = [&](size_t i) { return weights.empty() ? 1.0 : weights[i]; };

  double wsum = 0.0;
  Eigen::Vector3d cx = Eigen::Vector3d::Zero();
  Eigen::Vector3d cy = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    wsum += w(i);
    cx += w(i) * x[i];
    cy += w(i) * y[i];
  }
  if (!(wsum > 0)) return std::nullopt;
  cx /= wsum;
  cy /= wsum;

  // M = sum w (x - cx)(y - cy)^T; Horn's S_ab = M(a, b).
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  double spread = 0.0;
  for (size_t i = 0; i < n; ++i) {
    m += w(i) * (x[i] - cx) * (y[i] - cy).transpose();
    spread += w(i) * (x[i] - cx).squaredNorm();
  }
  Eigen::Matrix4d nmat;
  const double sxx = m(0, 0), sxy = m(0, 1), sxz = m(0, 2);
  const double syx = m(1, 0), syy = m(1, 1), syz = m(1, 2);
  const double szx = m(2, 0), szy = m(2, 1), szz = m(2, 2);
  nmat << sxx + syy + szz, syz - szy, szx - sxz, sxy - syx,  //
      syz - szy, sxx - syy - szz, sxy + syx, szx + sxz,      //
      szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy,     //
      sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(nmat);
  // A collinear set leaves the rotation about its line free: the top two eigenvalues tie.
  const Eigen::Vector4d ev = eig.eigenvalues();
  if (!(spread > 0) || std::abs(ev[3] - ev[2]) < 1e-12 * spread) return std::nullopt;
  const Eigen::Vector4d q = eig.eigenvectors().col(3);
  const Eigen::Matrix3d r = MatrixFromQuaternion(q);
  return RigidTransform{r, cy - r * cx};
}

}  // namespace handkin
