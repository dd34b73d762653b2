// Joint type 1a, hinge: one axis, fixed to the proximal bone (PIP, DIP, IP and, in the paper's
// models, most other joints). Its axis starts along the main helical direction.
#include "core/kinematics/joint_types/joint_type_entries.h"

namespace handkin {
namespace {

std::vector<std::vector<Eigen::Vector3d>> Starts(const Eigen::Matrix3d& e) {
  return {{e.col(0)}};
}

}  // namespace

const JointTypeInfo kHinge1a = {
    .type = JointType::k1a,
    .name = "1a",
    .display_name = "hinge",
    .axes = 1,
    .dof = 1,
    .orthogonal = true,
    .intersecting = true,
    .coupled = false,
    .parametrisation = AxisParametrisation::kFreeAxes,
    .frame_from_translations = false,
    .osim = OsimJoint::kPinJoint,
    .starts = &Starts,
};

}  // namespace handkin
