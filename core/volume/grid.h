// A 3-D voxel grid placed in the scanner frame.
//
// Voxel (i, j, k) has its centre at index_to_scanner * (i, j, k, 1), in millimetres in a
// right-handed RAS frame (NIfTI's convention; NRRD's LPS is converted on reading). Data
// are stored with i fastest: linear index i + nx * (j + ny * k).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>

namespace handkin {

struct Grid {
  std::array<int64_t, 3> dims{0, 0, 0};
  Eigen::Matrix4d index_to_scanner = Eigen::Matrix4d::Identity();

  // An axis-aligned grid: voxel (0,0,0) centred at origin, steps of `spacing` along x, y, z.
  static Grid AxisAligned(const std::array<int64_t, 3>& dims, const Eigen::Vector3d& spacing,
                          const Eigen::Vector3d& origin);

  int64_t VoxelCount() const { return dims[0] * dims[1] * dims[2]; }
  int64_t Linear(int64_t i, int64_t j, int64_t k) const { return i + dims[0] * (j + dims[1] * k); }
  bool Contains(int64_t i, int64_t j, int64_t k) const {
    return i >= 0 && j >= 0 && k >= 0 && i < dims[0] && j < dims[1] && k < dims[2];
  }

  // The 3x3 part: columns are the steps along i, j and k in millimetres.
  Eigen::Matrix3d Directions() const { return index_to_scanner.topLeftCorner<3, 3>(); }
  Eigen::Vector3d Origin() const { return index_to_scanner.topRightCorner<3, 1>(); }
  // Lengths of the three steps (mm).
  Eigen::Vector3d Spacing() const;
  double VoxelVolume() const;

  Eigen::Vector3d IndexToScanner(const Eigen::Vector3d& ijk) const {
    return Directions() * ijk + Origin();
  }
  Eigen::Vector3d ScannerToIndex(const Eigen::Vector3d& xyz) const;

  // The largest distance (mm) between corresponding corners of the two grids' boxes, or
  // infinity if the dimensions differ.
  double CornerDistance(const Grid& other) const;

  // "512 x 300 x 120 voxels of 0.38 x 0.38 x 0.38 mm".
  std::string Describe() const;
};

}  // namespace handkin
