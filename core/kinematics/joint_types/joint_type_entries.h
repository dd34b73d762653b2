// The eight joint types' entries, each defined in its own file of this folder, and the starts
// several of them share. Internal to core/kinematics: everyone else asks InfoOf(type).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/kinematics/joint_type.h"

namespace handkin {

extern const JointTypeInfo kHinge1a;
extern const JointTypeInfo kCoupledHinge2cia;
extern const JointTypeInfo kCondyloid2oia;
extern const JointTypeInfo kObliqueCondyloid2ia;
extern const JointTypeInfo kSaddle2ona;
extern const JointTypeInfo kObliqueSaddle2na;
extern const JointTypeInfo kBall3oia;
extern const JointTypeInfo kSaddlePivot3ona;

// Two axes: both orders of the two main helical directions, and the main one with the
// least-spread one (the order matters: the second axis turns with the first).
std::vector<std::vector<Eigen::Vector3d>> TwoAxisStarts(const Eigen::Matrix3d& e);
// Three axes: all six orders of the helical directions.
std::vector<std::vector<Eigen::Vector3d>> ThreeAxisStarts(const Eigen::Matrix3d& e);

}  // namespace handkin
