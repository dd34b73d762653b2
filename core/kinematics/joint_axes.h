// The modelled motion of a joint (eqs. 9, 14, 15): a chain of rotation axes, each fixed to
// the proximal bone (the first) or to the preceding axis.
//
// Axes are given as they lie in the reference posture, in the scanner frame of the reference
// posture (the paper's convention). Rotating about axis 1 by q1 carries axes 2..n with it,
// so the motion is M = M1(q1) * M2(q2) * ... * Mn(qn), Mk the rotation about the line
// (a_k, p_k). Its rotation is eq. 9; the displacement of the distal centroid c_d is eq. 15,
// which for intersecting axes (all p_k equal) reduces to eq. 14.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "core/geometry/rigid_transform.h"
#include "core/kinematics/joint_type.h"

namespace handkin {

struct JointAxis {
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();  // unit
  Eigen::Vector3d point = Eigen::Vector3d::Zero();       // any point of the axis (mm)
};

struct JointAxes {
  JointType type = JointType::k1a;
  std::vector<JointAxis> axes;  // InfoOf(type).axes of them
  double coupling = 0.0;        // 2cia: the second axis turns by coupling * q

  // The angle about each axis for the joint's coordinates (InfoOf(type).dof of them).
  std::vector<double> AxisAngles(std::span<const double> coordinates) const;
  // eq. 9.
  Eigen::Matrix3d Rotation(std::span<const double> coordinates) const;
  // The rigid motion of the distal bone relative to the proximal bone.
  RigidTransform Motion(std::span<const double> coordinates) const;
};

// Comparing axes (a fit with a truth, one estimate with another). Axes have no sign.
// The angle between two axis directions (radians), accurate near zero.
double AxisAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b);
// How far line `a` passes from line `b` at b's point nearest `near` (mm): for axes that are
// nearly parallel, their offset where it matters - at the joint.
double AxisOffsetNear(const JointAxis& a, const JointAxis& b, const Eigen::Vector3d& near);

}  // namespace handkin
