// Joint type 2ia: two intersecting axes at any angle.
#include "core/kinematics/joint_types/joint_type_entries.h"

namespace handkin {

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
    .starts = &TwoAxisStarts,
};

}  // namespace handkin
