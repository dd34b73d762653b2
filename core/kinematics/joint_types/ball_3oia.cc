// Joint type 3oia, ball: three orthogonal intersecting axes, started in all six orders of the
// helical directions.
#include "core/kinematics/joint_types/joint_type_entries.h"

namespace handkin {

const JointTypeInfo kBall3oia = {
    .type = JointType::k3oia,
    .name = "3oia",
    .display_name = "ball",
    .axes = 3,
    .dof = 3,
    .orthogonal = true,
    .intersecting = true,
    .coupled = false,
    .parametrisation = AxisParametrisation::kOrthonormalFrame,
    .frame_from_translations = false,
    .osim = OsimJoint::kCustomJoint,
    .starts = &ThreeAxisStarts,
};

}  // namespace handkin
