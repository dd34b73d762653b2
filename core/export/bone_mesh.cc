#include "core/export/bone_mesh.h"

#include <fmt/format.h>
#include <meshoptimizer.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/VolumeToMesh.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <mutex>
#include <string>
#include <vector>

#include "core/geometry/distance_transform.h"

namespace handkin {
namespace {

void InitializeOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

// Quadric edge collapse down to the budget, within the error bound; unused vertices dropped.
TriangleMesh Decimate(const TriangleMesh& mesh, const BoneMeshOptions& options) {
  const size_t budget = 3 * static_cast<size_t>(options.max_triangles);
  if (mesh.triangles.size() * 3 <= budget) return mesh;
  std::vector<float> positions;
  positions.reserve(3 * mesh.vertices.size());
  for (const Eigen::Vector3d& v : mesh.vertices)
    for (int k = 0; k < 3; ++k) positions.push_back(static_cast<float>(v[k]));
  std::vector<unsigned> indices;
  indices.reserve(3 * mesh.triangles.size());
  for (const auto& t : mesh.triangles)
    for (int v : t) indices.push_back(static_cast<unsigned>(v));
  // meshoptimizer's error is relative to the mesh's extent.
  const double extent = (mesh.BoundsMax() - mesh.BoundsMin()).maxCoeff();
  std::vector<unsigned> kept(indices.size());
  kept.resize(meshopt_simplify(kept.data(), indices.data(), indices.size(), positions.data(),
                               mesh.vertices.size(), 3 * sizeof(float), budget,
                               static_cast<float>(options.max_error_mm / extent)));
  TriangleMesh out;
  std::vector<int32_t> remap(mesh.vertices.size(), -1);
  for (size_t i = 0; i < kept.size(); i += 3) {
    std::array<int32_t, 3> t;
    for (int k = 0; k < 3; ++k) {
      int32_t& r = remap[kept[i + k]];
      if (r < 0) {
        r = static_cast<int32_t>(out.vertices.size());
        out.vertices.push_back(mesh.vertices[kept[i + k]]);
      }
      t[k] = r;
    }
    out.triangles.push_back(t);
  }
  return out;
}

// A bone's box in the label map (LabelVolume::BoneBoxes), grown by the band the distance
// field needs.
using Box = VoxelBox;
constexpr int kBand = 3;  // voxels of distance field kept around the surface

// Signed distance (voxel units) to the voxels' outer faces: the exact Euclidean distance
// transform to the other side, less half a voxel, so linear interpolation crosses zero on the
// face between an inside and an outside voxel centre and the surface encloses what was
// segmented. Then `steps` passes of a [1 2 1] filter per axis take off the staircase.
std::vector<float> SignedDistance(const LabelVolume& labels, uint8_t code, const Box& box,
                                  const std::array<int, 3>& n, int steps) {
  std::vector<uint8_t> inside(static_cast<size_t>(n[0]) * n[1] * n[2], 0), outside;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const int64_t x = box.lo[0] - kBand + i, y = box.lo[1] - kBand + j,
                      z = box.lo[2] - kBand + k;
        if (labels.grid.Contains(x, y, z) && labels.bone_codes[labels.grid.Linear(x, y, z)] == code)
          inside[i + n[0] * (j + static_cast<size_t>(n[1]) * k)] = 1;
      }
  outside.resize(inside.size());
  for (size_t v = 0; v < inside.size(); ++v) outside[v] = inside[v] ? 0 : 1;
  const std::vector<double> to_inside = SquaredDistanceTransform(inside, n);
  const std::vector<double> to_outside = SquaredDistanceTransform(outside, n);
  std::vector<float> d(inside.size());
  for (size_t v = 0; v < d.size(); ++v) {
    const double s = inside[v] ? -(std::sqrt(to_outside[v]) - 0.5) : std::sqrt(to_inside[v]) - 0.5;
    d[v] = static_cast<float>(std::clamp(s, -double{kBand}, double{kBand}));
  }
  const std::array<size_t, 3> stride = {1, static_cast<size_t>(n[0]),
                                        static_cast<size_t>(n[0]) * n[1]};
  std::vector<float> tmp(d.size());
  for (int pass = 0; pass < steps; ++pass) {
    for (int axis = 0; axis < 3; ++axis) {
      for (int k = 0; k < n[2]; ++k)
        for (int j = 0; j < n[1]; ++j)
          for (int i = 0; i < n[0]; ++i) {
            const std::array<int, 3> at = {i, j, k};
            const size_t v = i + stride[1] * j + stride[2] * k;
            const bool first = at[axis] == 0, last = at[axis] == n[axis] - 1;
            const float a = first ? d[v] : d[v - stride[axis]];
            const float b = last ? d[v] : d[v + stride[axis]];
            tmp[v] = 0.25f * a + 0.5f * d[v] + 0.25f * b;
          }
      d.swap(tmp);
    }
  }
  return d;
}

// Smoothing a distance field shrinks thin parts (a phalanx a few voxels across loses a third
// of its volume in one pass). The isovalue that leaves as many voxel centres inside as the
// segmentation has restores it: midway between the field's count-th and next smallest values.
// Unsmoothed, that is 0 - the voxel faces.
double VolumePreservingIsovalue(std::vector<float> d, int64_t inside) {
  const size_t k =
      static_cast<size_t>(std::clamp<int64_t>(inside, 1, static_cast<int64_t>(d.size()) - 1));
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k), d.end());
  const float above = d[k];
  const float below = *std::max_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k));
  return 0.5 * (double{above} + double{below});
}

TriangleMesh MeshOf(const LabelVolume& labels, Bone bone, const Box& box,
                    const BoneMeshOptions& options) {
  std::array<int, 3> n;
  for (int a = 0; a < 3; ++a) n[a] = static_cast<int>(box.hi[a] - box.lo[a] + 1 + 2 * kBand);
  const std::vector<float> d =
      SignedDistance(labels, LabelVolume::CodeOf(bone), box, n, options.smoothing_steps);
  openvdb::FloatGrid::Ptr field = openvdb::FloatGrid::create(static_cast<float>(kBand));
  field->setGridClass(openvdb::GRID_LEVEL_SET);
  auto access = field->getAccessor();
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const float v = d[i + n[0] * (j + static_cast<size_t>(n[1]) * k)];
        if (v < kBand) access.setValue(openvdb::Coord(i, j, k), v);  // deep inside too
      }
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> triangles;
  std::vector<openvdb::Vec4I> quads;
  openvdb::tools::volumeToMesh(*field, points, triangles, quads,
                               VolumePreservingIsovalue(d, labels.voxel_counts[Index(bone)]),
                               /*adaptivity=*/0.0);
  TriangleMesh mesh;
  mesh.vertices.reserve(points.size());
  const Eigen::Vector3d origin(static_cast<double>(box.lo[0] - kBand),
                               static_cast<double>(box.lo[1] - kBand),
                               static_cast<double>(box.lo[2] - kBand));
  for (const openvdb::Vec3s& p : points) {
    mesh.vertices.push_back(
        labels.grid.IndexToScanner(origin + Eigen::Vector3d(p.x(), p.y(), p.z())));
  }
  const auto index = [](unsigned v) { return static_cast<int32_t>(v); };
  for (const openvdb::Vec3I& t : triangles) {
    mesh.triangles.push_back({index(t[0]), index(t[1]), index(t[2])});
  }
  for (const openvdb::Vec4I& q : quads) {
    mesh.triangles.push_back({index(q[0]), index(q[1]), index(q[2])});
    mesh.triangles.push_back({index(q[0]), index(q[2]), index(q[3])});
  }
  // The winding follows the field's sign convention, and the grid's transform may mirror (a
  // left-handed index frame): settle it by the enclosed volume.
  if (mesh.SignedVolume() < 0) {
    for (auto& t : mesh.triangles) std::swap(t[1], t[2]);
  }
  return Decimate(mesh, options);
}

}  // namespace

bool BoneMeshOptions::IsValid(std::string* why) const {
  if (smoothing_steps < 0 || smoothing_steps > 50) {
    *why = "smoothing_steps must be in [0, 50]";
    return false;
  }
  if (max_triangles < 100) {
    *why = "max_triangles must be at least 100";
    return false;
  }
  if (!(max_error_mm > 0.0 && max_error_mm <= 10.0)) {
    *why = "max_error_mm must be in (0, 10]";
    return false;
  }
  if (max_box_voxels < 1000) {
    *why = "max_box_voxels must be at least 1000";
    return false;
  }
  return true;
}

namespace {

bool TooLarge(const Box& box, const BoneMeshOptions& options) {
  int64_t voxels = 1;
  for (int a = 0; a < 3; ++a) {
    voxels *= box.hi[a] - box.lo[a] + 1 + 2 * kBand;
    if (voxels > options.max_box_voxels) return true;
  }
  return false;
}

}  // namespace

StatusOr<TriangleMesh> BoneSurfaceMesh(const LabelVolume& labels, Bone bone,
                                       const BoneMeshOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgumentError("mesh-options-invalid", why);
  InitializeOpenVdb();
  const Box box = labels.BoneBoxes()[Index(bone)];
  if (box.empty())
    return NotFoundError("bone-missing", fmt::format("no voxels of {}", NameOf(bone)));
  if (TooLarge(box, options)) {
    return InvalidArgumentError(
        "bone-too-large",
        fmt::format("{} spans a box of more than {} voxels", NameOf(bone), options.max_box_voxels));
  }
  return MeshOf(labels, bone, box, options);
}

std::array<std::optional<TriangleMesh>, kBoneCount> BoneSurfaceMeshes(
    const LabelVolume& labels, const BoneMeshOptions& options) {
  InitializeOpenVdb();
  const auto boxes = labels.BoneBoxes();
  std::array<std::optional<TriangleMesh>, kBoneCount> out;
  for (int b = 0; b < kBoneCount; ++b) {
    if (boxes[b].empty() || TooLarge(boxes[b], options)) continue;
    out[b] = MeshOf(labels, static_cast<Bone>(b), boxes[b], options);
  }
  return out;
}

}  // namespace handkin
