// Joint type 2oia, condyloid: two orthogonal intersecting axes (the finger MCPs of every model in
// the paper), kept orthonormal as two columns of one rotation.
#include "core/kinematics/joint_types/joint_type_entries.h"

namespace handkin {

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
    .starts = &TwoAxisStarts,
};

}  // namespace handkin
