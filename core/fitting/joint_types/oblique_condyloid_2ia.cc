// Joint type 2ia: two intersecting axes at any angle.
#include "core/fitting/joint_types/joint_type_fit.h"

namespace handkin {
namespace {

std::vector<std::vector<Eigen::Vector3d>> Starts(const Eigen::Matrix3d& e) {
  return TwoAxisStarts(e);
}

}  // namespace

const JointTypeFit kObliqueCondyloid2ia = {JointType::k2ia, AxisParametrisation::kFreeAxes,
                                           &Starts};

}  // namespace handkin
