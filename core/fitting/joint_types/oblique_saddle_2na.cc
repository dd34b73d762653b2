// Joint type 2na: two non-intersecting axes at any angle (the thumb CMC of the paper's
// motion-capture model).
#include "core/fitting/joint_types/joint_type_fit.h"

namespace handkin {
namespace {

std::vector<std::vector<Eigen::Vector3d>> Starts(const Eigen::Matrix3d& e) {
  return TwoAxisStarts(e);
}

}  // namespace

const JointTypeFit kObliqueSaddle2na = {JointType::k2na, AxisParametrisation::kFreeAxes, &Starts};

}  // namespace handkin
