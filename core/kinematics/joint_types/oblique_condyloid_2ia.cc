// Joint type 2ia: two intersecting axes at any angle.
#include "core/kinematics/joint_types/joint_type_entries.h"

namespace handkin {
namespace {

std::vector<std::vector<Eigen::Vector3d>> Starts(const Eigen::Matrix3d& e) {
  return TwoAxisStarts(e);
}

}  // namespace

const JointTypeInfo kObliqueCondyloid2ia = {
    .type = JointType::k2ia,
    .name = "2ia",
    .display_name = "oblique condyloid",
    .axes = 2,
    .dof = 2,
    .orthogonal = false,
    .intersecting = true,
    .coupled = false,
    .parametrisation = AxisParametrisation::kFreeAxes,
    .frame_from_translations = false,
    .osim = OsimJoint::kCustomJoint,
    .starts = &Starts,
};

}  // namespace handkin
