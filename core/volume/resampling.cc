#include "core/volume/resampling.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

namespace handkin {
namespace {

// [1 2 1] / 4 along axis `a`, clamped at the faces.
void SmoothAlong(GreyVolume& v, int a) {
  const auto& d = v.grid.dims;
  const int64_t stride = a == 0 ? 1 : (a == 1 ? d[0] : d[0] * d[1]);
  const int64_t n = d[a];
  if (n < 2) return;
  std::vector<float> line(static_cast<size_t>(n));
  const std::array<int64_t, 3> other = a == 0   ? std::array<int64_t, 3>{1, d[1], d[2]}
                                       : a == 1 ? std::array<int64_t, 3>{d[0], 1, d[2]}
                                                : std::array<int64_t, 3>{d[0], d[1], 1};
  for (int64_t k = 0; k < other[2]; ++k) {
    for (int64_t j = 0; j < other[1]; ++j) {
      for (int64_t i = 0; i < other[0]; ++i) {
        const int64_t start = v.grid.Linear(i, j, k);
        for (int64_t s = 0; s < n; ++s) line[s] = v.values[static_cast<size_t>(start + s * stride)];
        for (int64_t s = 0; s < n; ++s) {
          const float lo = line[static_cast<size_t>(std::max<int64_t>(s - 1, 0))];
          const float hi = line[static_cast<size_t>(std::min<int64_t>(s + 1, n - 1))];
          v.values[static_cast<size_t>(start + s * stride)] = 0.25f * (lo + hi) + 0.5f * line[s];
        }
      }
    }
  }
}

}  // namespace

GreyVolume Coarsened(const GreyVolume& image, double voxel_mm) {
  const Eigen::Vector3d spacing = image.grid.Spacing();
  std::array<int64_t, 3> f, n;
  for (int a = 0; a < 3; ++a) {
    // Whole blocks only: a partial block at the far face would average fewer voxels than its
    // place on the coarse grid says (its centre lies nearer the face); its voxels are dropped.
    f[a] = std::clamp<int64_t>(std::llround(voxel_mm / spacing[a]), 1, image.grid.dims[a]);
    n[a] = image.grid.dims[a] / f[a];
  }
  GreyVolume out;
  out.grid.dims = n;
  Eigen::Matrix4d scale = Eigen::Matrix4d::Identity();
  for (int a = 0; a < 3; ++a) {
    scale(a, a) = static_cast<double>(f[a]);
    scale(a, 3) = 0.5 * static_cast<double>(f[a] - 1);
  }
  out.grid.index_to_scanner = image.grid.index_to_scanner * scale;
  const size_t count = static_cast<size_t>(n[0] * n[1] * n[2]);
  std::vector<double> sum(count, 0.0);
  std::vector<int> hits(count, 0);
  const auto& d = image.grid.dims;
  size_t p = 0;
  for (int64_t k = 0; k < d[2]; ++k) {
    for (int64_t j = 0; j < d[1]; ++j) {
      const size_t row = static_cast<size_t>(n[0] * (j / f[1] + n[1] * (k / f[2])));
      for (int64_t i = 0; i < d[0]; ++i, ++p) {
        if (i / f[0] >= n[0] || j / f[1] >= n[1] || k / f[2] >= n[2]) continue;
        const size_t c = row + static_cast<size_t>(i / f[0]);
        sum[c] += image.values[p];
        ++hits[c];
      }
    }
  }
  out.values.resize(count);
  for (size_t c = 0; c < count; ++c)
    out.values[c] = hits[c] ? static_cast<float>(sum[c] / hits[c]) : 0.0f;
  for (int a = 0; a < 3; ++a) SmoothAlong(out, a);
  return out;
}

}  // namespace handkin
