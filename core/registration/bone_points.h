// Bone points by dipolarity (paper Section II-B).
//
// Each bone's grey values are padded with zeros outside its mask (the mask's own 0/1 values
// when there is no image). The dipolarity of a voxel is the length of the sum, over the eight
// corners of its 3x3x3 neighbourhood, of (I(corner) - I(centre)) times the corner's offset
// (in millimetres): the difference of the density-weighted centroids of brighter and darker
// neighbours. It is high near strong edges: the mask's boundary, and high-contrast image
// edges where the image has them. The top-q % voxels are kept, q chosen so that a bone gets
// two points per boundary voxel of its mask (both sides of the edge), clamped to
// [min_points, max_points] (2,000 to 20,000 for the paper's bones at (0.38 mm)^3), and each is
// refined to the sub-voxel peak of the score along the three grid axes. With an image, the point
// then moves to the image's own edge along the dipole within image_edge_reach_mm: where the
// image has a marked edge it wins over the segmenter's boundary, which only told where to look.
// The edge is where the (tricubically interpolated, unpadded) image crosses half the bright
// level of the edges around it - an iso-surface of the blurred image, which moves with the bone
// whatever the voxel grid; a profile's own maximum would depend on its direction, i.e. on the
// grid. On grids coarser than edge_sample_spacing_mm the edge is sampled several times per
// voxel. Measured on the phantom (tests/bench/registration_bench, 20 postures), image points
// beat mask points on every bone class and grid (at 0.76 mm: metacarpals 0.10 vs 0.82 deg
// median, distal phalanges 0.95 vs 6.5 deg), so with an image the image decides everywhere.
// The dipole's direction (toward brighter voxels, so into the bone at its boundary) is kept as
// the point's normal.
#pragma once

#include <Eigen/Core>
#include <span>
#include <string>
#include <vector>

#include "core/hand/topology.h"
#include "core/util/parallel.h"
#include "core/util/status.h"
#include "core/volume/volume.h"

namespace handkin {

struct PointExtractionOptions {
  int min_points = 2000;
  int max_points = 20000;
  // With an image, each point moves to the image's own edge within this distance (mm).
  double image_edge_reach_mm = 1.0;
  // ... if the image rises there by at least this share of its bright level; points without
  // such an edge behind them (segmentation artefacts) are dropped.
  double min_edge_contrast = 0.4;
  // ... and if its bright side reaches this share of the mean bright level of the edges
  // around it (darker ones lie in a banding stripe, which distorts them).
  double min_bright_share = 0.75;
  // With an image, the edge is sampled about this far apart (mm) across the boundary, several
  // times per voxel on coarse grids; 0: once per voxel.
  double edge_sample_spacing_mm = 0.4;
  bool IsValid(std::string* why) const;
};

struct BonePoints {
  Bone bone = Bone::kMC2;
  std::vector<Eigen::Vector3d> points;                 // mm, scanner frame
  std::vector<Eigen::Vector3d> normals;                // unit, toward brighter (into the bone)
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // mean of the points
  int64_t mask_voxels = 0;
  double quantile_percent = 0;  // q: the share of the padded box's voxels kept
};

// The points of each bone in `bones` (empty: every bone present). `image`, if given, must lie
// on the label map's grid (CheckSameGrid). Bones absent from the label map are skipped.
StatusOr<std::vector<BonePoints>> ExtractBonePoints(const LabelVolume& labels,
                                                    const GreyVolume* image,
                                                    std::span<const Bone> bones,
                                                    const PointExtractionOptions& options,
                                                    ParallelFor& parallel);

// One posture's files read and turned into bone points: the label map, and the grey image on
// its grid if `image_path` is not empty (kInvalidArgument "image-grid-mismatch" otherwise).
StatusOr<std::vector<BonePoints>> ReadBonePoints(const std::string& labels_path,
                                                 const std::string& image_path,
                                                 const LabelReadOptions& read,
                                                 std::span<const Bone> bones,
                                                 ParallelFor& parallel);

}  // namespace handkin
