// Forward kinematics: joint coordinates in, every bone's pose out - the continuous
// representation of the hand the paper's introduction asks for.
//
// Joints are given by their axes in the reference posture (JointAxes). The root MC2 moves by
// `root`; every other bone's motion is its parent's motion times its joint's motion:
// P_child = P_parent * M_joint(q).
#pragma once

#include <array>
#include <span>
#include <vector>

#include "core/geometry/rigid_transform.h"
#include "core/hand/topology.h"
#include "core/kinematics/joint_axes.h"

namespace handkin {

// One joint's coordinates (radians), InfoOf(type).dof of them; all 18 joints in enum order.
using JointCoordinates = std::array<std::vector<double>, kJointCount>;

std::array<RigidTransform, kBoneCount> ForwardKinematics(
    const std::array<JointAxes, kJointCount>& joints, const RigidTransform& root,
    const JointCoordinates& coordinates);

}  // namespace handkin
