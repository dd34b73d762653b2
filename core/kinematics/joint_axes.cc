#include "core/kinematics/joint_axes.h"

#include <cassert>

#include "core/geometry/rotation.h"

namespace handkin {

std::vector<double> JointAxes::AxisAngles(std::span<const double> coordinates) const {
  assert(static_cast<int>(coordinates.size()) == InfoOf(type).dof);
  if (InfoOf(type).coupled) return {coordinates[0], coupling * coordinates[0]};
  return {coordinates.begin(), coordinates.end()};
}

Eigen::Matrix3d JointAxes::Rotation(std::span<const double> coordinates) const {
  const std::vector<double> q = AxisAngles(coordinates);
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  for (size_t k = 0; k < axes.size(); ++k) r = r * Rot(axes[k].direction, q[k]);
  return r;
}

RigidTransform JointAxes::Motion(std::span<const double> coordinates) const {
  const std::vector<double> q = AxisAngles(coordinates);
  RigidTransform m;
  for (size_t k = 0; k < axes.size(); ++k) {
    m = m * RotationAboutLine(axes[k].direction, axes[k].point, q[k]);
  }
  return m;
}

double AxisAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), std::abs(a.dot(b)));
}

double AxisOffsetNear(const JointAxis& a, const JointAxis& b, const Eigen::Vector3d& near) {
  const Eigen::Vector3d on_b = b.point + b.direction * b.direction.dot(near - b.point);
  const Eigen::Vector3d d = on_b - a.point;
  return (d - a.direction * a.direction.dot(d)).norm();
}

}  // namespace handkin
