// Triangle meshes: the phantom's bone shapes (binary STL in, metres or millimetres).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "core/util/status.h"

namespace handkin {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int32_t, 3>> triangles;

  // Enclosed volume by the divergence theorem (positive for outward-facing triangles).
  double SignedVolume() const;
  // Centroid of the enclosed solid (not of the vertices).
  Eigen::Vector3d SolidCentroid() const;
  Eigen::Vector3d BoundsMin() const;
  Eigen::Vector3d BoundsMax() const;
  void Scale(double factor);
  void Transform(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation);
};

// Parses a binary STL. Vertices shared by triangles are merged when bit-identical, so the
// mesh is indexed. Fails with reason "stl-invalid" on truncated or malformed data.
StatusOr<TriangleMesh> ParseBinaryStl(std::span<const uint8_t> bytes);

}  // namespace handkin
