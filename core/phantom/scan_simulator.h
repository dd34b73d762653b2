// One posture of the phantom as a lab delivers it: an MRI-like grey-value volume and the
// label map segmented from it.
//
// The image is formed at the acquisition resolution ((0.76 mm)^3 by default) and interpolated
// to the segmentation grid ((0.38 mm)^3), as in the paper (Section II-A): bright cancellous
// bone (fatty marrow) with a trabecular texture, a dark cortical rim that is thinner in small
// bones, soft tissue with a brighter subcutaneous fat layer, dark tendons running along the
// bones, air outside the hand, partial-volume blur at every boundary (a Gaussian point-spread
// function), Rician noise at the acquisition scale and the dark banding stripes of balanced
// FFE; the interpolation to the segmentation grid is cubic. The label map follows the
// cancellous/cortical boundary, as the paper's segmenters did, with the imperfections of
// manual work (Section IV-A): a smoothly varying boundary offset, a slice-by-slice offset, a
// per-bone threshold offset, and now and then a slab of slices left out. Each posture has its
// own field of view, origin and slab tilt.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/phantom/hand_model.h"
#include "core/volume/grid.h"

namespace handkin {

struct ScanOptions {
  // Voxel sizes along the slab's three axes (mm): anisotropic grids (0.4 x 0.4 x 0.8) are
  // what many labs segment on.
  Eigen::Vector3d voxel_mm = Eigen::Vector3d::Constant(0.38);              // segmentation grid
  Eigen::Vector3d acquisition_voxel_mm = Eigen::Vector3d::Constant(0.76);  // image formed here
  double psf_sigma_factor = 0.5;           // Gaussian point-spread width, in acquisition voxels
  double margin_mm = 8.0;                  // field of view beyond the outermost bone
  double max_tilt_deg = 4.0;               // slab orientation against the scanner axes
  bool image = true;                       // also simulate the grey-value image
  double noise_sigma = 0.03;               // Rician noise, relative to the marrow signal
  double boundary_jitter_mm = 0.2;         // smooth offset of the segmented boundary
  double slice_jitter_mm = 0.1;            // per-slice offset (slice-by-slice manual work)
  double threshold_spread_mm = 0.15;       // per bone and posture
  double missing_slab_probability = 0.08;  // per bone and posture
  double banding_depth = 0.7;              // 0: no banding stripes
  // The segmenter's bias: positive grows every label (a generous, "thick" segmentation),
  // negative shrinks it (mm, along the boundary's normal).
  double segmentation_offset_mm = 0.0;
  bool IsValid(std::string* why) const;
};

struct Scan {
  Grid grid;                    // the segmentation grid (labels and image share it)
  std::vector<uint8_t> labels;  // docs/design.md's default label values, 0 background
  std::vector<int16_t> image;   // empty unless ScanOptions::image
  std::array<int64_t, kBoneCount> voxel_counts{};
  std::vector<std::string> imperfections;  // "PP3: 5 slices missing", for the truth file
};

// Renders the bones `bones` (the others are left out of both volumes) at `poses`.
// Deterministic for a seed.
Scan SimulateScan(const HandModel& model, const std::array<RigidTransform, kBoneCount>& poses,
                  std::span<const Bone> bones, const ScanOptions& options, uint64_t seed);

}  // namespace handkin
