// Joint type 2na: two non-intersecting axes at any angle (the thumb CMC of the paper's
// motion-capture model).
#include "core/kinematics/joint_types/joint_type_entries.h"

namespace handkin {

const JointTypeInfo kObliqueSaddle2na = {
    .type = JointType::k2na,
    .name = "2na",
    .display_name = "oblique saddle",
    .axes = 2,
    .dof = 2,
    .orthogonal = false,
    .intersecting = false,
    .coupled = false,
    .parametrisation = AxisParametrisation::kFreeAxes,
    .frame_from_translations = false,
    .osim = OsimJoint::kJointChain,
    .starts = &TwoAxisStarts,
};

}  // namespace handkin
