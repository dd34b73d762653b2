// Rigid motions and the bone-pose conventions of the paper.
//
// A RigidTransform maps x to R x + t (millimetres, scanner frame of the reference posture).
// A bone pose is reported the paper's way (eq. 4): the rotation R and the displacement of the
// bone centroid c, t_c = R c + t - c, so that x' = R (x - c) + c + t_c. Taking translation at
// the centroid keeps rotation error from leaking into it.
#pragma once

#include <Eigen/Core>

namespace handkin {

struct RigidTransform {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  static RigidTransform Identity() { return {}; }
  // x' = R (x - c) + c + centroid_displacement.
  static RigidTransform FromCentroidDisplacement(const Eigen::Matrix3d& rotation,
                                                 const Eigen::Vector3d& centroid_displacement,
                                                 const Eigen::Vector3d& centroid);

  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return rotation * x + translation; }
  // (a * b)(x) = a(b(x)).
  RigidTransform operator*(const RigidTransform& b) const {
    return {rotation * b.rotation, rotation * b.translation + translation};
  }
  RigidTransform Inverse() const {
    return {rotation.transpose(), -(rotation.transpose() * translation)};
  }
  // t_c = R c + t - c: how far the point c moves.
  Eigen::Vector3d CentroidDisplacement(const Eigen::Vector3d& centroid) const {
    return rotation * centroid + translation - centroid;
  }
  Eigen::Matrix4d ToMatrix() const;
};

// A rotation about the line through `point` with direction `axis` (unit) by `angle` rad.
RigidTransform RotationAboutLine(const Eigen::Vector3d& axis, const Eigen::Vector3d& point,
                                 double angle);

// The relative motion of a joint's distal bone with respect to its proximal bone (eqs. 7-8),
// from the two bones' poses in centroid form. rotation = R_p^-1 R_d (eq. 7);
// centroid_displacement = R_p^-1 (c_d + t_d - t_p - c_p) + c_p - c_d (eq. 8), which is how far
// the distal centroid moves in the proximal bone's reference frame.
struct RelativeMotion {
  Eigen::Matrix3d rotation;
  Eigen::Vector3d centroid_displacement;
};
RelativeMotion RelativeMotionOf(const Eigen::Matrix3d& proximal_rotation,
                                const Eigen::Vector3d& proximal_displacement,
                                const Eigen::Vector3d& proximal_centroid,
                                const Eigen::Matrix3d& distal_rotation,
                                const Eigen::Vector3d& distal_displacement,
                                const Eigen::Vector3d& distal_centroid);

}  // namespace handkin
