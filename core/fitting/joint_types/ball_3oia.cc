// Joint type 3oia, ball: three orthogonal intersecting axes, started in all six orders of the
// helical directions.
#include "core/fitting/joint_types/joint_type_fit.h"

namespace handkin {
namespace {

std::vector<std::vector<Eigen::Vector3d>> Starts(const Eigen::Matrix3d& e) {
  return ThreeAxisStarts(e);
}

}  // namespace

const JointTypeFit kBall3oia = {JointType::k3oia, AxisParametrisation::kOrthonormalFrame, &Starts};

}  // namespace handkin
