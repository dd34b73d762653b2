// Joint type 3ona, saddle plus pivot: three orthogonal axes, none meeting the next (eq. 15); the
// paper's complex model gives it to CMC1.
#include "core/fitting/joint_types/joint_type_fit.h"

namespace handkin {
namespace {

std::vector<std::vector<Eigen::Vector3d>> Starts(const Eigen::Matrix3d& e) {
  return ThreeAxisStarts(e);
}

}  // namespace

const JointTypeFit kSaddlePivot3ona = {JointType::k3ona, AxisParametrisation::kOrthonormalFrame,
                                       &Starts};

}  // namespace handkin
