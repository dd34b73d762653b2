#include "core/fitting/joint_types/joint_type_fit.h"

namespace handkin {

const JointTypeFit& FitOf(JointType type) {
  switch (type) {
    case JointType::k1a: return kHinge1a;
    case JointType::k2cia: return kCoupledHinge2cia;
    case JointType::k2oia: return kCondyloid2oia;
    case JointType::k2ia: return kObliqueCondyloid2ia;
    case JointType::k2ona: return kSaddle2ona;
    case JointType::k2na: return kObliqueSaddle2na;
    case JointType::k3oia: return kBall3oia;
    case JointType::k3ona: return kSaddlePivot3ona;
  }
  return kHinge1a;
}

std::vector<std::vector<Eigen::Vector3d>> TwoAxisStarts(const Eigen::Matrix3d& e) {
  // The order matters (the second axis turns with the first): both orders of the two main
  // directions, and the main one with the least-spread one.
  return {{e.col(0), e.col(1)}, {e.col(1), e.col(0)}, {e.col(0), e.col(2)}};
}

std::vector<std::vector<Eigen::Vector3d>> ThreeAxisStarts(const Eigen::Matrix3d& e) {
  std::vector<std::vector<Eigen::Vector3d>> starts;
  const int orders[6][3] = {{0, 1, 2}, {1, 0, 2}, {0, 2, 1}, {2, 0, 1}, {1, 2, 0}, {2, 1, 0}};
  for (const auto& o : orders) starts.push_back({e.col(o[0]), e.col(o[1]), e.col(o[2])});
  return starts;
}

}  // namespace handkin
