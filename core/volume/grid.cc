#include "core/volume/grid.h"

#include <fmt/format.h>

#include <Eigen/LU>
#include <cmath>
#include <limits>

namespace handkin {

Grid Grid::AxisAligned(const std::array<int64_t, 3>& dims, const Eigen::Vector3d& spacing,
                       const Eigen::Vector3d& origin) {
  Grid g;
  g.dims = dims;
  g.index_to_scanner.setIdentity();
  g.index_to_scanner.topLeftCorner<3, 3>() = spacing.asDiagonal();
  g.index_to_scanner.topRightCorner<3, 1>() = origin;
  return g;
}

double Grid::VoxelVolume() const {
  return std::abs(Directions().determinant());
}

Eigen::Vector3d Grid::Spacing() const {
  return Directions().colwise().norm().transpose();
}

Eigen::Vector3d Grid::ScannerToIndex(const Eigen::Vector3d& xyz) const {
  return Directions().inverse() * (xyz - Origin());
}

double Grid::CornerDistance(const Grid& other) const {
  if (dims != other.dims) return std::numeric_limits<double>::infinity();
  double worst = 0.0;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d ijk((c & 1) ? dims[0] - 1 : 0, (c & 2) ? dims[1] - 1 : 0,
                              (c & 4) ? dims[2] - 1 : 0);
    worst = std::max(worst, (IndexToScanner(ijk) - other.IndexToScanner(ijk)).norm());
  }
  return worst;
}

std::string Grid::Describe() const {
  const Eigen::Vector3d s = Spacing();
  return fmt::format("{} x {} x {} voxels of {:.4g} x {:.4g} x {:.4g} mm", dims[0], dims[1],
                     dims[2], s[0], s[1], s[2]);
}

}  // namespace handkin
