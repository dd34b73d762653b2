// Joint type 2oia, condyloid: two orthogonal intersecting axes (the finger MCPs of every model in
// the paper), kept orthonormal as two columns of one rotation.
#include "core/fitting/joint_types/joint_type_fit.h"

namespace handkin {
namespace {

std::vector<std::vector<Eigen::Vector3d>> Starts(const Eigen::Matrix3d& e) {
  return TwoAxisStarts(e);
}

}  // namespace

const JointTypeFit kCondyloid2oia = {JointType::k2oia, AxisParametrisation::kOrthonormalFrame,
                                     &Starts};

}  // namespace handkin
