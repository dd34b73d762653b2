#include "core/registration/point_distance_grid.h"

#include <algorithm>

#include "core/geometry/distance_transform.h"

namespace handkin {

PointDistanceGrid PointDistanceGrid::Build(std::span<const Eigen::Vector3d> points, double cell_mm,
                                           double reach_mm) {
  PointDistanceGrid g;
  g.inv_cell_ = 1.0 / cell_mm;
  g.reach_ = reach_mm;
  if (points.empty()) return g;
  Eigen::Vector3d lo = points[0], hi = points[0];
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  g.origin_ = lo.array() - reach_mm;
  for (int a = 0; a < 3; ++a) {
    g.n_[a] = static_cast<int>(std::ceil((hi[a] - lo[a] + 2 * reach_mm) / cell_mm)) + 1;
  }
  std::vector<uint8_t> occupied(static_cast<size_t>(g.n_[0]) * g.n_[1] * g.n_[2], 0);
  for (const auto& p : points) {
    const Eigen::Vector3d u = (p - g.origin_) * g.inv_cell_;
    const long i = std::lround(u.x()), j = std::lround(u.y()), k = std::lround(u.z());
    occupied[static_cast<size_t>(i + g.n_[0] * (j + static_cast<long>(g.n_[1]) * k))] = 1;
  }
  const std::vector<double> d2 = SquaredDistanceTransform(occupied, g.n_);
  g.distance_.resize(d2.size());
  for (size_t i = 0; i < d2.size(); ++i) {
    g.distance_[i] = static_cast<float>(std::min(reach_mm, std::sqrt(d2[i]) * cell_mm));
  }
  return g;
}

}  // namespace handkin
