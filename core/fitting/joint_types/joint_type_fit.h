// How each of the eight joint types is fitted: how eq. 11's axes are parametrised for Ceres
// and where the optimisation starts. One file per type (hinge_1a.cc, ...) describes it.
//
// Orthogonal types keep their axes as the columns of one rotation (a unit quaternion on
// ceres::QuaternionManifold), so they stay exactly orthonormal; the others keep each axis on
// ceres::SphereManifold<3>. Starting axes come from the principal directions of the measured
// rotation vectors (the helical axes): e1 spreads most, then e2, then e3.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/kinematics/joint_type.h"

namespace handkin {

enum class AxisParametrisation { kFreeAxes, kOrthonormalFrame };

struct JointTypeFit {
  JointType type;
  AxisParametrisation parametrisation;
  // Starting axes: each entry is one start with InfoOf(type).axes unit vectors.
  std::vector<std::vector<Eigen::Vector3d>> (*starts)(const Eigen::Matrix3d& principal);
};

const JointTypeFit& FitOf(JointType type);

// The per-type descriptors, defined in their own files.
extern const JointTypeFit kHinge1a;
extern const JointTypeFit kCoupledHinge2cia;
extern const JointTypeFit kCondyloid2oia;
extern const JointTypeFit kObliqueCondyloid2ia;
extern const JointTypeFit kSaddle2ona;
extern const JointTypeFit kObliqueSaddle2na;
extern const JointTypeFit kBall3oia;
extern const JointTypeFit kSaddlePivot3ona;

// Starts shared by several types.
std::vector<std::vector<Eigen::Vector3d>> TwoAxisStarts(const Eigen::Matrix3d& e);
std::vector<std::vector<Eigen::Vector3d>> ThreeAxisStarts(const Eigen::Matrix3d& e);

}  // namespace handkin
