#include "core/geometry/triangle_mesh.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <unordered_map>

namespace handkin {

double TriangleMesh::SignedVolume() const {
  double v = 0.0;
  for (const auto& t : triangles) {
    v += vertices[t[0]].dot(vertices[t[1]].cross(vertices[t[2]]));
  }
  return v / 6.0;
}

Eigen::Vector3d TriangleMesh::SolidCentroid() const {
  // Sum of tetrahedra (origin, a, b, c): volume-weighted centroids.
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  double v = 0.0;
  for (const auto& t : triangles) {
    const Eigen::Vector3d& a = vertices[t[0]];
    const Eigen::Vector3d& b = vertices[t[1]];
    const Eigen::Vector3d& d = vertices[t[2]];
    const double tv = a.dot(b.cross(d)) / 6.0;
    v += tv;
    c += tv * (a + b + d) / 4.0;
  }
  return c / v;
}

Eigen::Vector3d TriangleMesh::BoundsMin() const {
  Eigen::Vector3d m = Eigen::Vector3d::Constant(INFINITY);
  for (const auto& p : vertices) m = m.cwiseMin(p);
  return m;
}

Eigen::Vector3d TriangleMesh::BoundsMax() const {
  Eigen::Vector3d m = Eigen::Vector3d::Constant(-INFINITY);
  for (const auto& p : vertices) m = m.cwiseMax(p);
  return m;
}

void TriangleMesh::Scale(double factor) {
  for (auto& p : vertices) p *= factor;
}

void TriangleMesh::Transform(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation) {
  for (auto& p : vertices) p = rotation * p + translation;
}

StatusOr<TriangleMesh> ParseBinaryStl(std::span<const uint8_t> bytes) {
  constexpr size_t kHeader = 84;
  constexpr size_t kRecord = 50;
  if (bytes.size() < kHeader) {
    return InvalidArgumentError(
        "stl-invalid",
        fmt::format("STL data has {} bytes, less than its 84-byte header", bytes.size()));
  }
  uint32_t count;
  std::memcpy(&count, bytes.data() + 80, 4);
  if (bytes.size() < kHeader + static_cast<size_t>(count) * kRecord) {
    return InvalidArgumentError(
        "stl-invalid",
        fmt::format("STL data declares {} triangles but holds only {} bytes", count, bytes.size()));
  }
  TriangleMesh mesh;
  mesh.triangles.reserve(count);
  struct KeyHash {
    size_t operator()(const std::array<float, 3>& k) const {
      uint32_t u[3];
      std::memcpy(u, k.data(), 12);
      return (static_cast<size_t>(u[0]) * 73856093u) ^ (static_cast<size_t>(u[1]) * 19349663u) ^
             (static_cast<size_t>(u[2]) * 83492791u);
    }
  };
  std::unordered_map<std::array<float, 3>, int32_t, KeyHash> index;
  for (uint32_t t = 0; t < count; ++t) {
    const uint8_t* rec = bytes.data() + kHeader + static_cast<size_t>(t) * kRecord;
    std::array<int32_t, 3> tri;
    for (int v = 0; v < 3; ++v) {
      std::array<float, 3> p;
      std::memcpy(p.data(), rec + 12 + 12 * v, 12);
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) {
        return InvalidArgumentError("stl-invalid",
                                    fmt::format("STL triangle {} has a non-finite vertex", t));
      }
      auto [it, inserted] = index.try_emplace(p, static_cast<int32_t>(mesh.vertices.size()));
      if (inserted) mesh.vertices.emplace_back(p[0], p[1], p[2]);
      tri[v] = it->second;
    }
    mesh.triangles.push_back(tri);
  }
  return mesh;
}

}  // namespace handkin
