#include "core/geometry/haar_ball.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/geometry/rotation.h"

namespace handkin {
namespace {

constexpr double kPi = std::numbers::pi;

// Solves t - sin t = c for t in [0, pi] (c in [0, pi]) by safeguarded Newton steps.
double AngleFromHaarRadius(double rho) {
  const double c = kPi * rho * rho * rho;
  if (c <= 0) return 0.0;
  if (c >= kPi) return kPi;
  double lo = 0.0, hi = kPi;
  double t = std::min(kPi, std::cbrt(6.0 * c));  // t - sin t ~ t^3 / 6
  for (int i = 0; i < 60; ++i) {
    const double f = t - std::sin(t) - c;
    if (std::abs(f) < 1e-15 * std::max(1.0, c)) break;
    if (f > 0)
      hi = t;
    else
      lo = t;
    const double df = 1.0 - std::cos(t);
    double next = df > 1e-300 ? t - f / df : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    t = next;
  }
  return t;
}

}  // namespace

Eigen::Vector3d HaarBallFromRotation(const Eigen::Matrix3d& rotation) {
  // From the unit quaternion (w, v) with w >= 0: the angle t = 2 atan2(|v|, w), its sine
  // 2 w |v|, and the axis v / |v|. Clustering maps every hypothesis here, so no second
  // trigonometric call and no detour through the rotation vector.
  const Eigen::Vector4d q = QuaternionFromMatrix(rotation);  // w >= 0
  const double w = q[0];
  const Eigen::Vector3d v = q.tail<3>();
  const double vn = v.norm();
  if (vn < 1e-300) return Eigen::Vector3d::Zero();
  const double t = 2.0 * std::atan2(vn, w);
  // For small t, (t - sin t) loses digits; its series t^3/6 - t^5/120 does not.
  const double f = t < 1e-3 ? t * t * t / 6.0 - std::pow(t, 5) / 120.0 : t - 2.0 * w * vn;
  return v * (std::cbrt(f / kPi) / vn);
}

Eigen::Matrix3d RotationFromHaarBall(const Eigen::Vector3d& r) {
  const double rho = r.norm();
  if (rho < 1e-300) return Eigen::Matrix3d::Identity();
  const double t = AngleFromHaarRadius(std::min(rho, 1.0));
  return MatrixFromRotationVector(r * (t / rho));
}

}  // namespace handkin
