#include "core/geometry/distance_transform.h"

#include <cstddef>
#include <limits>

namespace handkin {
namespace {

// 1-D squared Euclidean distance transform (Felzenszwalb & Huttenlocher 2012): out[q] =
// min_p (q - p)^2 + f[p]. Non-features carry a huge finite f, which the lower envelope of
// parabolas handles without special cases.
void DistanceTransform1D(const std::vector<double>& f, std::vector<double>& out,
                         std::vector<int>& vtx, std::vector<double>& z) {
  const int n = static_cast<int>(f.size());
  const double inf = std::numeric_limits<double>::infinity();
  int k = 0;
  vtx[0] = 0;
  z[0] = -inf;
  z[1] = inf;
  for (int q = 1; q < n; ++q) {
    double s;
    for (;;) {  // z[0] = -inf ends the loop at k = 0 at the latest
      const int p = vtx[k];
      s = ((f[q] + static_cast<double>(q) * q) - (f[p] + static_cast<double>(p) * p)) /
          (2.0 * (q - p));
      if (s > z[k]) break;
      --k;
    }
    ++k;
    vtx[k] = q;
    z[k] = s;
    z[k + 1] = inf;
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[k + 1] < q) ++k;
    const int p = vtx[k];
    out[q] = static_cast<double>(q - p) * (q - p) + f[p];
  }
}

}  // namespace

std::vector<double> SquaredDistanceTransform(const std::vector<uint8_t>& feature,
                                             const std::array<int, 3>& n) {
  constexpr double kFar = 1e20;
  std::vector<double> d(feature.size());
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = feature[i] ? 0.0 : kFar;
  const std::array<int64_t, 3> stride = {1, n[0], static_cast<int64_t>(n[0]) * n[1]};
  for (int a = 0; a < 3; ++a) {
    const int u = (a + 1) % 3, v = (a + 2) % 3;
    std::vector<double> f(n[a]), out(n[a]), z(n[a] + 1);
    std::vector<int> vtx(n[a]);
    for (int j = 0; j < n[v]; ++j) {
      for (int i = 0; i < n[u]; ++i) {
        const int64_t base = i * stride[u] + j * stride[v];
        for (int k = 0; k < n[a]; ++k) f[k] = d[base + k * stride[a]];
        DistanceTransform1D(f, out, vtx, z);
        for (int k = 0; k < n[a]; ++k) d[base + k * stride[a]] = out[k];
      }
    }
  }
  return d;
}

}  // namespace handkin
