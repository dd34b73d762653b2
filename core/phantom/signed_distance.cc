#include "core/phantom/signed_distance.h"

#include <limits>

#include "core/geometry/distance_transform.h"

namespace handkin {
namespace {

// The solid enclosed by a mesh: every voxel the surface passes through, and every voxel that
// cannot be reached from the grid's border without crossing the surface. Unlike ray parity or
// winding numbers this is blind to triangle orientation, duplicated sheets and inner walls,
// all of which the PD5 mesh has.
std::vector<uint8_t> SolidVoxels(const TriangleMesh& mesh, const Eigen::Vector3d& origin, double h,
                                 const std::array<int, 3>& n) {
  const int64_t sy = n[0], sz = static_cast<int64_t>(n[0]) * n[1];
  const size_t count = static_cast<size_t>(sz) * n[2];
  enum : uint8_t { kUnknown = 0, kSurface = 1, kExterior = 2 };
  std::vector<uint8_t> state(count, kUnknown);
  // Samples a third of a voxel apart cannot step over a voxel the surface crosses.
  for (const auto& tri : mesh.triangles) {
    const Eigen::Vector3d& p0 = mesh.vertices[tri[0]];
    const Eigen::Vector3d e1 = mesh.vertices[tri[1]] - p0;
    const Eigen::Vector3d e2 = mesh.vertices[tri[2]] - p0;
    const double longest = std::max({e1.norm(), e2.norm(), (e2 - e1).norm()});
    const int steps = static_cast<int>(std::ceil(longest / (h / 3))) + 1;
    for (int a = 0; a <= steps; ++a) {
      for (int b = 0; a + b <= steps; ++b) {
        const Eigen::Vector3d p =
            p0 + (static_cast<double>(a) / steps) * e1 + (static_cast<double>(b) / steps) * e2;
        const Eigen::Vector3d u = (p - origin) / h;
        const int64_t i = std::lround(u.x()), j = std::lround(u.y()), k = std::lround(u.z());
        if (i >= 0 && j >= 0 && k >= 0 && i < n[0] && j < n[1] && k < n[2]) {
          state[i + sy * j + sz * k] = kSurface;
        }
      }
    }
  }
  // Flood the exterior from the border (6-connected).
  std::vector<int64_t> queue;
  auto seed = [&](int64_t p) {
    if (state[p] == kUnknown) {
      state[p] = kExterior;
      queue.push_back(p);
    }
  };
  for (int k = 0; k < n[2]; ++k) {
    for (int j = 0; j < n[1]; ++j) {
      for (int i = 0; i < n[0]; ++i) {
        if (i == 0 || j == 0 || k == 0 || i == n[0] - 1 || j == n[1] - 1 || k == n[2] - 1) {
          seed(i + sy * j + sz * k);
        }
      }
    }
  }
  while (!queue.empty()) {
    const int64_t p = queue.back();
    queue.pop_back();
    const int64_t i = p % sy, j = (p / sy) % n[1], k = p / sz;
    if (i > 0) seed(p - 1);
    if (i + 1 < n[0]) seed(p + 1);
    if (j > 0) seed(p - sy);
    if (j + 1 < n[1]) seed(p + sy);
    if (k > 0) seed(p - sz);
    if (k + 1 < n[2]) seed(p + sz);
  }
  std::vector<uint8_t> solid(count);
  for (size_t p = 0; p < count; ++p) solid[p] = state[p] != kExterior;
  return solid;
}

}  // namespace

SignedDistanceField SignedDistanceField::FromMesh(const TriangleMesh& mesh, double spacing,
                                                  double margin) {
  SignedDistanceField f;
  f.spacing_ = spacing;
  f.inv_spacing_ = 1.0 / spacing;
  f.margin_ = margin;
  const Eigen::Vector3d lo = mesh.BoundsMin().array() - margin;
  const Eigen::Vector3d hi = mesh.BoundsMax().array() + margin;
  f.origin_ = lo;
  for (int a = 0; a < 3; ++a) f.n_[a] = static_cast<int>(std::ceil((hi[a] - lo[a]) / spacing)) + 1;
  const size_t count = static_cast<size_t>(f.n_[0]) * f.n_[1] * f.n_[2];

  const std::vector<uint8_t> inside = SolidVoxels(mesh, f.origin_, spacing, f.n_);
  std::vector<uint8_t> outside(count);
  for (size_t i = 0; i < count; ++i) outside[i] = !inside[i];
  const std::vector<double> to_inside = SquaredDistanceTransform(inside, f.n_);
  const std::vector<double> to_outside = SquaredDistanceTransform(outside, f.n_);
  std::vector<float> raw(count);
  for (size_t i = 0; i < count; ++i) {
    // The surface runs through the centres of the voxels it crosses, which count as solid:
    // the zero level belongs there, not half a voxel further out.
    raw[i] = static_cast<float>(inside[i] ? -(std::sqrt(to_outside[i]) - 1.0) * spacing
                                          : std::sqrt(std::min(to_inside[i], 1e12)) * spacing);
  }
  // One separable [1 2 1]/4 pass takes the voxel staircase out of the level sets.
  const std::array<int64_t, 3> stride = {1, f.n_[0], static_cast<int64_t>(f.n_[0]) * f.n_[1]};
  for (int a = 0; a < 3; ++a) {
    std::vector<float> next = raw;
    for (int k = 0; k < f.n_[2]; ++k) {
      for (int j = 0; j < f.n_[1]; ++j) {
        for (int i = 0; i < f.n_[0]; ++i) {
          const int idx[3] = {i, j, k};
          if (idx[a] == 0 || idx[a] == f.n_[a] - 1) continue;
          const int64_t p = i + stride[1] * j + stride[2] * k;
          next[p] = 0.25f * raw[p - stride[a]] + 0.5f * raw[p] + 0.25f * raw[p + stride[a]];
        }
      }
    }
    raw.swap(next);
  }
  f.d_ = std::move(raw);
  return f;
}

double SignedDistanceField::InsideVolume() const {
  int64_t n = 0;
  for (float v : d_) n += v < 0;
  return static_cast<double>(n) * spacing_ * spacing_ * spacing_;
}

Eigen::Vector3d SignedDistanceField::InsideCentroid() const {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int64_t n = 0;
  size_t p = 0;
  for (int k = 0; k < n_[2]; ++k) {
    for (int j = 0; j < n_[1]; ++j) {
      for (int i = 0; i < n_[0]; ++i, ++p) {
        if (d_[p] >= 0) continue;
        sum += Eigen::Vector3d(i, j, k);
        ++n;
      }
    }
  }
  return origin_ + spacing_ * sum / static_cast<double>(std::max<int64_t>(n, 1));
}

double SignedDistanceField::OutsideValue(const Eigen::Vector3d& u) const {
  // Distance to the grid box plus the margin the grid already spans: never inside.
  const Eigen::Vector3d hi(n_[0] - 1, n_[1] - 1, n_[2] - 1);
  const Eigen::Vector3d below = (-u).cwiseMax(0.0);
  const Eigen::Vector3d above = (u - hi).cwiseMax(0.0);
  return margin_ + spacing_ * (below + above).norm();
}

}  // namespace handkin
