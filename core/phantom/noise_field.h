// Smooth random fields for the phantom's imperfections: value noise on a lattice, smoothly
// interpolated, in [-1, 1], with features about `scale_mm` across. Deterministic for a seed.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>

namespace handkin {

class NoiseField {
 public:
  NoiseField() = default;
  NoiseField(uint64_t seed, double scale_mm) : seed_(seed), inv_scale_(1.0 / scale_mm) {}

  // Hot in the scan simulation: inlined.
  double operator()(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d u = p * inv_scale_;
    const double fx = std::floor(u.x()), fy = std::floor(u.y()), fz = std::floor(u.z());
    const int64_t ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy),
                  iz = static_cast<int64_t>(fz);
    const double tx = Smooth(u.x() - fx), ty = Smooth(u.y() - fy), tz = Smooth(u.z() - fz);
    double c[2][2];
    for (int dz = 0; dz < 2; ++dz) {
      for (int dy = 0; dy < 2; ++dy) {
        const double a = Lattice(ix, iy + dy, iz + dz), b = Lattice(ix + 1, iy + dy, iz + dz);
        c[dz][dy] = a + tx * (b - a);
      }
    }
    const double c0 = c[0][0] + ty * (c[0][1] - c[0][0]);
    const double c1 = c[1][0] + ty * (c[1][1] - c[1][0]);
    return c0 + tz * (c1 - c0);
  }

 private:
  static double Smooth(double t) { return t * t * (3.0 - 2.0 * t); }
  double Lattice(int64_t x, int64_t y, int64_t z) const {
    uint64_t h = seed_ ^ (static_cast<uint64_t>(x) * 0x9E3779B97F4A7C15ULL) ^
                 (static_cast<uint64_t>(y) * 0xC2B2AE3D27D4EB4FULL) ^
                 (static_cast<uint64_t>(z) * 0x165667B19E3779F9ULL);
    h = (h ^ (h >> 30)) * 0xBF58476D1CE4E5B9ULL;
    h = (h ^ (h >> 27)) * 0x94D049BB133111EBULL;
    h ^= h >> 31;
    return static_cast<double>(h >> 11) * 0x1.0p-52 - 1.0;
  }

  uint64_t seed_ = 0;
  double inv_scale_ = 1.0;
};

}  // namespace handkin
