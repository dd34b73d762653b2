// Joint type 3ona, saddle plus pivot: three orthogonal axes, none meeting the next (eq. 15); the
// paper's complex model gives it to CMC1.
#include "core/kinematics/joint_types/joint_type_entries.h"

namespace handkin {

const JointTypeInfo kSaddlePivot3ona = {
    .type = JointType::k3ona,
    .name = "3ona",
    .display_name = "saddle plus pivot",
    .axes = 3,
    .dof = 3,
    .orthogonal = true,
    .intersecting = false,
    .coupled = false,
    .parametrisation = AxisParametrisation::kOrthonormalFrame,
    // Rotations alone leave the frame free; only the translations decide it (eq. 15), so
    // every start is refined jointly with the axes' positions.
    .frame_from_translations = true,
    .osim = OsimJoint::kJointChain,
    .starts = &ThreeAxisStarts,
};

}  // namespace handkin
