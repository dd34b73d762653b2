// A signed distance field of a closed triangle mesh, sampled on a regular grid: negative
// inside, positive outside, in millimetres.
//
// Built by voxelising the mesh (the surface's voxels plus whatever the outside cannot reach,
// so that non-manifold edges, flipped triangles and inner walls do no harm) and an exact Euclidean
// distance transform of the inside and outside sets (Felzenszwalb & Huttenlocher), lightly
// smoothed. Accurate to about half the grid spacing, which is all the phantom needs: its bones
// *are* the zero level set of this field.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "core/geometry/triangle_mesh.h"

namespace handkin {

class SignedDistanceField {
 public:
  SignedDistanceField() = default;

  // The grid covers the mesh's bounds plus `margin` on every side; beyond it Sample returns
  // at least `margin`.
  static SignedDistanceField FromMesh(const TriangleMesh& mesh, double spacing, double margin);

  // Trilinear interpolation. Hot: inlined.
  double Sample(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d u = (p - origin_) * inv_spacing_;
    if (!(u.x() >= 0 && u.y() >= 0 && u.z() >= 0 && u.x() < n_[0] - 1 && u.y() < n_[1] - 1 &&
          u.z() < n_[2] - 1)) {
      return OutsideValue(u);
    }
    const int i = static_cast<int>(u.x()), j = static_cast<int>(u.y()), k = static_cast<int>(u.z());
    const double fx = u.x() - i, fy = u.y() - j, fz = u.z() - k;
    const size_t sx = 1, sy = static_cast<size_t>(n_[0]), sz = sy * static_cast<size_t>(n_[1]);
    const float* c =
        &d_[static_cast<size_t>(i) + sy * static_cast<size_t>(j) + sz * static_cast<size_t>(k)];
    const double c00 = c[0] + fx * (c[sx] - c[0]);
    const double c10 = c[sy] + fx * (c[sy + sx] - c[sy]);
    const double c01 = c[sz] + fx * (c[sz + sx] - c[sz]);
    const double c11 = c[sz + sy] + fx * (c[sz + sy + sx] - c[sz + sy]);
    const double c0 = c00 + fy * (c10 - c00);
    const double c1 = c01 + fy * (c11 - c01);
    return c0 + fz * (c1 - c0);
  }

  Eigen::Vector3d min_corner() const { return origin_; }
  Eigen::Vector3d max_corner() const {
    return origin_ + spacing_ * Eigen::Vector3d(n_[0] - 1, n_[1] - 1, n_[2] - 1);
  }
  double spacing() const { return spacing_; }
  // Volume of the region where the field is negative, counted on the grid (mm^3).
  double InsideVolume() const;
  // Centroid of that region (mm).
  Eigen::Vector3d InsideCentroid() const;

 private:
  double OutsideValue(const Eigen::Vector3d& u) const;

  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double spacing_ = 1.0;
  double inv_spacing_ = 1.0;
  double margin_ = 0.0;
  std::array<int, 3> n_{0, 0, 0};
  std::vector<float> d_;
};

}  // namespace handkin
