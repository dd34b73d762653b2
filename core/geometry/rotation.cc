#include "core/geometry/rotation.h"

#include <Eigen/SVD>
#include <cmath>
#include <numbers>

#include "core/util/random.h"

namespace handkin {

Eigen::Matrix3d Rot(const Eigen::Vector3d& a, double q) {
  return RotFromCosSin(a, std::cos(q), std::sin(q));
}

Eigen::Matrix3d RotFromCosSin(const Eigen::Vector3d& a, double c, double s) {
  const double cp = 1.0 - c;
  Eigen::Matrix3d r;
  r << c + cp * a.x() * a.x(), cp * a.x() * a.y() - a.z() * s, cp * a.x() * a.z() + a.y() * s,
      cp * a.x() * a.y() + a.z() * s, c + cp * a.y() * a.y(), cp * a.y() * a.z() - a.x() * s,
      cp * a.x() * a.z() - a.y() * s, cp * a.y() * a.z() + a.x() * s, c + cp * a.z() * a.z();
  return r;
}

double RotationAngle(const Eigen::Matrix3d& r) {
  const Eigen::Quaterniond q(r);
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
}

double AngDist(const Eigen::Matrix3d& r1, const Eigen::Matrix3d& r2) {
  return RotationAngle(r2 * r1.transpose());
}

Eigen::Vector4d QuaternionFromMatrix(const Eigen::Matrix3d& r) {
  Eigen::Quaterniond q(r);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return {q.w(), q.x(), q.y(), q.z()};
}

Eigen::Matrix3d MatrixFromQuaternion(const Eigen::Vector4d& wxyz) {
  Eigen::Quaterniond q(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
  q.normalize();
  return q.toRotationMatrix();
}

Eigen::Vector3d RotationVectorFromMatrix(const Eigen::Matrix3d& r) {
  const Eigen::Vector4d q = QuaternionFromMatrix(r);  // w >= 0
  const Eigen::Vector3d v = q.tail<3>();
  const double vn = v.norm();
  if (vn < 1e-300) return Eigen::Vector3d::Zero();
  const double angle = 2.0 * std::atan2(vn, q[0]);
  return v * (angle / vn);
}

Eigen::Matrix3d MatrixFromRotationVector(const Eigen::Vector3d& v) {
  const double angle = v.norm();
  if (angle < 1e-12) {
    // First-order exp map; exact to rounding at this size.
    return ProjectToRotation(Eigen::Matrix3d::Identity() + Skew(v));
  }
  return Rot(v / angle, angle);
}

Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

bool IsRotation(const Eigen::Matrix3d& r, double tol) {
  return (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= tol &&
         std::abs(r.determinant() - 1.0) <= tol;
}

Eigen::Matrix3d RandomRotation(Rng& rng) {
  const double u1 = rng.Uniform();
  const double u2 = 2.0 * std::numbers::pi * rng.Uniform();
  const double u3 = 2.0 * std::numbers::pi * rng.Uniform();
  const double a = std::sqrt(1.0 - u1);
  const double b = std::sqrt(u1);
  return MatrixFromQuaternion(
      {a * std::sin(u2), a * std::cos(u2), b * std::sin(u3), b * std::cos(u3)});
}

Eigen::Vector3d RandomUnitVector(Rng& rng) {
  const double z = rng.Uniform(-1.0, 1.0);
  const double phi = 2.0 * std::numbers::pi * rng.Uniform();
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

}  // namespace handkin
