// Joint type 2oia, condyloid: two orthogonal intersecting axes (the finger MCPs of every model in
// the paper), kept orthonormal as two columns of one rotation.
#include "core/kinematics/joint_types/joint_type_entries.h"

namespace handkin {
namespace {

std::vector<std::vector<Eigen::Vector3d>> Starts(const Eigen::Matrix3d& e) {
  return TwoAxisStarts(e);
}

}  // namespace

const JointTypeInfo kCondyloid2oia = {
    .type = JointType::k2oia,
    .name = "2oia",
    .display_name = "condyloid",
    .axes = 2,
    .dof = 2,
    .orthogonal = true,
    .intersecting = true,
    .coupled = false,
    .parametrisation = AxisParametrisation::kOrthonormalFrame,
    .frame_from_translations = false,
    .osim = OsimJoint::kCustomJoint,
    .starts = &Starts,
};

}  // namespace handkin
