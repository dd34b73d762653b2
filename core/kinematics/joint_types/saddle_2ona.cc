// Joint type 2ona, saddle: two orthogonal axes that do not meet (the thumb CMC of the paper's
// intermediate model); their positions follow eq. 15.
#include "core/kinematics/joint_types/joint_type_entries.h"

namespace handkin {

const JointTypeInfo kSaddle2ona = {
    .type = JointType::k2ona,
    .name = "2ona",
    .display_name = "saddle",
    .axes = 2,
    .dof = 2,
    .orthogonal = true,
    .intersecting = false,
    .coupled = false,
    .parametrisation = AxisParametrisation::kOrthonormalFrame,
    .frame_from_translations = false,
    .osim = OsimJoint::kJointChain,
    .starts = &TwoAxisStarts,
};

}  // namespace handkin
