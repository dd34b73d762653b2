#include "core/volume/interpolation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

namespace handkin {

double SampleCubic(const GreyVolume& image, const Eigen::Vector3d& ijk) {
  const auto& d = image.grid.dims;
  std::array<std::array<int64_t, 4>, 3> idx;
  std::array<std::array<double, 4>, 3> w;
  for (int a = 0; a < 3; ++a) {
    const double u = std::clamp(ijk[a], 0.0, static_cast<double>(d[a] - 1));
    const double f = std::floor(u);
    const double t = u - f;
    const int64_t i0 = static_cast<int64_t>(f);
    w[a] = {((-0.5 * t + 1.0) * t - 0.5) * t, (1.5 * t - 2.5) * t * t + 1.0,
            ((-1.5 * t + 2.0) * t + 0.5) * t, (0.5 * t - 0.5) * t * t};
    for (int k = 0; k < 4; ++k) idx[a][k] = std::clamp<int64_t>(i0 - 1 + k, 0, d[a] - 1);
  }
  double sum = 0;
  for (int z = 0; z < 4; ++z) {
    for (int y = 0; y < 4; ++y) {
      const float* row =
          &image.values[static_cast<size_t>(image.grid.Linear(0, idx[1][y], idx[2][z]))];
      const double r = w[0][0] * row[idx[0][0]] + w[0][1] * row[idx[0][1]] +
                       w[0][2] * row[idx[0][2]] + w[0][3] * row[idx[0][3]];
      sum += w[2][z] * w[1][y] * r;
    }
  }
  return sum;
}

double SampleLinear(const GreyVolume& image, const Eigen::Vector3d& ijk) {
  const auto& d = image.grid.dims;
  std::array<int64_t, 3> i0, i1;
  std::array<double, 3> t;
  for (int a = 0; a < 3; ++a) {
    const double u = std::clamp(ijk[a], 0.0, static_cast<double>(d[a] - 1));
    const double f = std::floor(u);
    t[a] = u - f;
    i0[a] = static_cast<int64_t>(f);
    i1[a] = std::min<int64_t>(i0[a] + 1, d[a] - 1);
  }
  auto at = [&](int64_t i, int64_t j, int64_t k) {
    return static_cast<double>(image.values[static_cast<size_t>(image.grid.Linear(i, j, k))]);
  };
  const double c00 = at(i0[0], i0[1], i0[2]) * (1 - t[0]) + at(i1[0], i0[1], i0[2]) * t[0];
  const double c10 = at(i0[0], i1[1], i0[2]) * (1 - t[0]) + at(i1[0], i1[1], i0[2]) * t[0];
  const double c01 = at(i0[0], i0[1], i1[2]) * (1 - t[0]) + at(i1[0], i0[1], i1[2]) * t[0];
  const double c11 = at(i0[0], i1[1], i1[2]) * (1 - t[0]) + at(i1[0], i1[1], i1[2]) * t[0];
  return (c00 * (1 - t[1]) + c10 * t[1]) * (1 - t[2]) + (c01 * (1 - t[1]) + c11 * t[1]) * t[2];
}

}  // namespace handkin
