// The starts several joint types share.
#include "core/kinematics/joint_types/joint_type_entries.h"

namespace handkin {

std::vector<std::vector<Eigen::Vector3d>> TwoAxisStarts(const Eigen::Matrix3d& e) {
  return {{e.col(0), e.col(1)}, {e.col(1), e.col(0)}, {e.col(0), e.col(2)}};
}

std::vector<std::vector<Eigen::Vector3d>> ThreeAxisStarts(const Eigen::Matrix3d& e) {
  std::vector<std::vector<Eigen::Vector3d>> starts;
  const int orders[6][3] = {{0, 1, 2}, {1, 0, 2}, {0, 2, 1}, {2, 0, 1}, {1, 2, 0}, {2, 1, 0}};
  for (const auto& o : orders) starts.push_back({e.col(o[0]), e.col(o[1]), e.col(o[2])});
  return starts;
}

}  // namespace handkin
