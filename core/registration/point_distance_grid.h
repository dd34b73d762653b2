// Distance to the nearest of a set of points, tabulated on a grid for O(1) lookups: how
// well a candidate motion lays one bone's points onto the other's.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <span>
#include <vector>

namespace handkin {

class PointDistanceGrid {
 public:
  PointDistanceGrid() = default;
  // Cells of `cell_mm`; the grid reaches `reach_mm` beyond the points. Distances are exact
  // between cell centres (Euclidean distance transform), so within half a cell of the truth.
  static PointDistanceGrid Build(std::span<const Eigen::Vector3d> points, double cell_mm,
                                 double reach_mm);

  // Nearest-cell distance (mm), at most reach_mm; reach_mm outside the grid. Hot: inlined.
  double Distance(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d u = (p - origin_) * inv_cell_;
    const long i = std::lround(u.x()), j = std::lround(u.y()), k = std::lround(u.z());
    if (i < 0 || j < 0 || k < 0 || i >= n_[0] || j >= n_[1] || k >= n_[2]) return reach_;
    return distance_[static_cast<size_t>(i + n_[0] * (j + static_cast<long>(n_[1]) * k))];
  }
  double reach() const { return reach_; }

 private:
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double inv_cell_ = 1.0;
  double reach_ = 0.0;
  std::array<int, 3> n_{0, 0, 0};
  std::vector<float> distance_;
};

}  // namespace handkin
