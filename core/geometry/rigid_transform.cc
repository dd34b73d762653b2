#include "core/geometry/rigid_transform.h"

#include "core/geometry/rotation.h"

namespace handkin {

RigidTransform RigidTransform::FromCentroidDisplacement(
    const Eigen::Matrix3d& rotation, const Eigen::Vector3d& centroid_displacement,
    const Eigen::Vector3d& centroid) {
  return {rotation, centroid + centroid_displacement - rotation * centroid};
}

Eigen::Matrix4d RigidTransform::ToMatrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation;
  m.topRightCorner<3, 1>() = translation;
  return m;
}

RigidTransform RotationAboutLine(const Eigen::Vector3d& axis, const Eigen::Vector3d& point,
                                 double angle) {
  const Eigen::Matrix3d r = Rot(axis, angle);
  return {r, point - r * point};
}

RelativeMotion RelativeMotionOf(const Eigen::Matrix3d& proximal_rotation,
                                const Eigen::Vector3d& proximal_displacement,
                                const Eigen::Vector3d& proximal_centroid,
                                const Eigen::Matrix3d& distal_rotation,
                                const Eigen::Vector3d& distal_displacement,
                                const Eigen::Vector3d& distal_centroid) {
  const Eigen::Matrix3d rp_inv = proximal_rotation.transpose();
  return {rp_inv * distal_rotation, rp_inv * (distal_centroid + distal_displacement -
                                              proximal_displacement - proximal_centroid) +
                                        proximal_centroid - distal_centroid};
}

}  // namespace handkin
