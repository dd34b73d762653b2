// Bone surfaces for the OpenSim bundle's Geometry folder: a triangle mesh per bone from the
// reference posture's segmentation.
//
// The surface is the zero set of a signed distance to the voxels' outer faces, from the exact
// Euclidean distance transform (core/geometry/distance_transform.h) and lightly smoothed to
// take the staircase off, at the isovalue that keeps the segmented volume; OpenVDB extracts it
// (tools::volumeToMesh) and meshoptimizer's quadric edge collapse (meshopt_simplify) decimates it
// to a triangle budget without moving the surface more than a bound. Meshing runs in voxel index
// space and the vertices are then carried to the scanner frame by the grid's transform, so
// anisotropic and oblique grids come out right. (OpenVDB's own topologyToLevelSet was tried first:
// its half-voxel offset comes and goes with its smoothing, and thin bones lost or gained 10-17 % of
// their volume.)
#pragma once

#include <array>
#include <cstdint>
#include <optional>

#include "core/geometry/triangle_mesh.h"
#include "core/hand/topology.h"
#include "core/util/status.h"
#include "core/volume/volume.h"

namespace handkin {

struct BoneMeshOptions {
  int smoothing_steps = 1;     // [1 2 1] filter passes over the distance field
  int max_triangles = 6000;    // decimation target per bone
  double max_error_mm = 0.25;  // decimation stops short of the target rather than move more
  // A bone whose box in the label map holds more voxels than this is not meshed: the
  // distance field takes some 40 bytes a voxel of the box, and no bone of a hand at any
  // scanner's grid comes near (MC1 at 0.2 mm: 4 million). A stray voxel far off, or a hostile
  // map, would otherwise make it the whole grid.
  int64_t max_box_voxels = int64_t{32} << 20;

  bool IsValid(std::string* why) const;
};

// Outward-facing triangles, millimetres, scanner frame. kNotFound "bone-missing" when the bone
// has no voxels; kInvalidArgument "bone-too-large" when its box exceeds max_box_voxels.
StatusOr<TriangleMesh> BoneSurfaceMesh(const LabelVolume& labels, Bone bone,
                                       const BoneMeshOptions& options = {});

// Every bone present, in one pass over the labels (bones without voxels, or too large to
// mesh, stay empty).
std::array<std::optional<TriangleMesh>, kBoneCount> BoneSurfaceMeshes(
    const LabelVolume& labels, const BoneMeshOptions& options = {});

}  // namespace handkin
