// Joint type 2cia, hinge with coupled longitudinal rotation: two intersecting axes and one
// coordinate q, R = rot(a1, q) rot(a2, c q), the coupling c fitted with the axes (it starts at 0).
// The second axis is the bone's longitudinal one, perpendicular to the hinge (Fig. 6): the
// axes are kept as an orthonormal frame. Free axes would let two near-parallel axes cancel
// each other's turns (c near -1, angles of half a turn) - the same rotations with angles that
// mean nothing. The second axis starts along either of the two lesser helical directions.
#include "core/kinematics/joint_types/joint_type_entries.h"

namespace handkin {
namespace {

std::vector<std::vector<Eigen::Vector3d>> Starts(const Eigen::Matrix3d& e) {
  return {{e.col(0), e.col(1)}, {e.col(0), e.col(2)}};
}

}  // namespace

const JointTypeInfo kCoupledHinge2cia = {
    .type = JointType::k2cia,
    .name = "2cia",
    .display_name = "hinge with coupled rotation",
    .axes = 2,
    .dof = 1,
    .orthogonal = true,
    .intersecting = true,
    .coupled = true,
    .parametrisation = AxisParametrisation::kOrthonormalFrame,
    .frame_from_translations = false,
    .osim = OsimJoint::kCustomJoint,
    .starts = &Starts,
};

}  // namespace handkin
