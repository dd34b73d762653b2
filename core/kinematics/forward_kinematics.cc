#include "core/kinematics/forward_kinematics.h"

namespace handkin {

std::array<RigidTransform, kBoneCount> ForwardKinematics(
    const std::array<JointAxes, kJointCount>& joints, const RigidTransform& root,
    const JointCoordinates& coordinates) {
  std::array<RigidTransform, kBoneCount> poses;
  poses[Index(kRootBone)] = root;
  for (Joint j : JointsInTreeOrder()) {
    const JointInfo& info = InfoOf(j);
    poses[Index(info.child)] =
        poses[Index(info.parent)] * joints[Index(j)].Motion(coordinates[Index(j)]);
  }
  return poses;
}

}  // namespace handkin
