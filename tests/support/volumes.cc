#include "tests/support/volumes.h"

#include <fstream>

#include "core/geometry/rotation.h"

namespace handkin::testing {

Grid ObliqueGrid(const std::array<int64_t, 3>& dims) {
  Grid g;
  g.dims = dims;
  const Eigen::Matrix3d r = Rot(Eigen::Vector3d(1, 2, 3).normalized(), 0.4);
  g.index_to_scanner.topLeftCorner<3, 3>() = r * Eigen::Vector3d(0.38, 0.5, 0.76).asDiagonal();
  g.index_to_scanner.topRightCorner<3, 1>() = Eigen::Vector3d(-12.5, 40.25, 101.0);
  return g;
}

std::vector<int64_t> SlabLabels(const Grid& grid, int count) {
  std::vector<int64_t> v(static_cast<size_t>(grid.VoxelCount()), 0);
  const int64_t width = std::max<int64_t>(1, (grid.dims[0] - 2) / count);
  for (int64_t k = 1; k + 1 < grid.dims[2]; ++k) {
    for (int64_t j = 1; j + 1 < grid.dims[1]; ++j) {
      for (int64_t i = 1; i + 1 < grid.dims[0]; ++i) {
        const int64_t slab = (i - 1) / width;
        if (slab < count) v[static_cast<size_t>(grid.Linear(i, j, k))] = slab + 1;
      }
    }
  }
  return v;
}

void PatchBytes(const std::string& path, size_t offset, const void* bytes, size_t n) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekp(static_cast<std::streamoff>(offset));
  f.write(static_cast<const char*>(bytes), static_cast<std::streamsize>(n));
}

}  // namespace handkin::testing
