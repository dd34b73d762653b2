// Rotations: the paper's rot(a, q) (eq. 10) and angdist (eq. 2), and conversions between
// rotation matrices, unit quaternions (w, x, y, z) and rotation vectors (axis * angle).
//
// Angles are radians inside core/; the JSON and the command line speak degrees.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace handkin {

class Rng;

// eq. 10: the rotation by angle q (radians, right-handed) about the unit axis a.
Eigen::Matrix3d Rot(const Eigen::Vector3d& a, double q);
// The same rotation from the angle's cosine and sine (c^2 + s^2 = 1), for callers that have
// them without the angle: it saves an atan2 and a sincos.
Eigen::Matrix3d RotFromCosSin(const Eigen::Vector3d& a, double c, double s);

// eq. 2: the angle of the rotation that carries r1 into r2, in [0, pi]. Computed from the
// quaternion of r2 * r1^T (2 atan2(|v|, |w|)) rather than acos of the trace, which loses
// half the significant digits near 0 and near pi; the value is the same.
double AngDist(const Eigen::Matrix3d& r1, const Eigen::Matrix3d& r2);

// The rotation angle of r in [0, pi].
double RotationAngle(const Eigen::Matrix3d& r);

// Unit quaternion as (w, x, y, z) with w >= 0 (one of the two representatives, fixed so that
// equal rotations give equal quaternions).
Eigen::Vector4d QuaternionFromMatrix(const Eigen::Matrix3d& r);
// Accepts any non-zero quaternion (w, x, y, z); it is normalised first.
Eigen::Matrix3d MatrixFromQuaternion(const Eigen::Vector4d& wxyz);

// Rotation vector (the log map): axis * angle, angle in [0, pi]. At angle pi the sign of the
// axis is arbitrary.
Eigen::Vector3d RotationVectorFromMatrix(const Eigen::Matrix3d& r);
// The exp map; accurate for tiny vectors too.
Eigen::Matrix3d MatrixFromRotationVector(const Eigen::Vector3d& v);

// The rotation nearest to m in the Frobenius norm (SVD, determinant forced to +1).
Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& m);

// True if r is orthonormal with determinant +1 within tol.
bool IsRotation(const Eigen::Matrix3d& r, double tol = 1e-9);

// A rotation drawn from the uniform (Haar) distribution on SO(3) (Shoemake's method).
Eigen::Matrix3d RandomRotation(Rng& rng);

// A unit vector drawn uniformly from the sphere.
Eigen::Vector3d RandomUnitVector(Rng& rng);

// Skew-symmetric cross-product matrix [v]x.
Eigen::Matrix3d Skew(const Eigen::Vector3d& v);

constexpr double DegToRad(double deg) {
  return deg * 0.017453292519943295;
}
constexpr double RadToDeg(double rad) {
  return rad * 57.29577951308232;
}

}  // namespace handkin
