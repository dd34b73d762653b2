// Joint type 1a, hinge: one axis, fixed to the proximal bone (PIP, DIP, IP and, in the paper's
// models, most other joints). Its axis starts along the main helical direction.
#include "core/fitting/joint_types/joint_type_fit.h"

namespace handkin {
namespace {

std::vector<std::vector<Eigen::Vector3d>> Starts(const Eigen::Matrix3d& e) {
  return {{e.col(0)}};
}

}  // namespace

const JointTypeFit kHinge1a = {JointType::k1a, AxisParametrisation::kFreeAxes, &Starts};

}  // namespace handkin
