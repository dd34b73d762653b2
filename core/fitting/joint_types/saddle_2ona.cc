// Joint type 2ona, saddle: two orthogonal axes that do not meet (the thumb CMC of the paper's
// intermediate model); their positions follow eq. 15.
#include "core/fitting/joint_types/joint_type_fit.h"

namespace handkin {
namespace {

std::vector<std::vector<Eigen::Vector3d>> Starts(const Eigen::Matrix3d& e) {
  return TwoAxisStarts(e);
}

}  // namespace

const JointTypeFit kSaddle2ona = {JointType::k2ona, AxisParametrisation::kOrthonormalFrame,
                                  &Starts};

}  // namespace handkin
