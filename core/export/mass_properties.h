// Mass, centre of mass and inertia of every bone from its segmentation - what the OpenSim
// export gives each Body (OpenSim refuses massless end bodies).
//
// Each voxel is a solid parallelepiped of uniform density spanned by the grid's three steps,
// so a bone's figures are exact for the segmented solid: the voxels' centres as point masses
// (parallel-axis terms) plus each voxel's own inertia, m/12 sum_k (|e_k|^2 I - e_k e_k^T).
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>

#include "core/hand/topology.h"
#include "core/volume/volume.h"

namespace handkin {

struct MassProperties {
  int64_t voxels = 0;
  double volume_mm3 = 0;
  double mass_kg = 0;
  Eigen::Vector3d centroid_mm = Eigen::Vector3d::Zero();     // scanner frame
  Eigen::Matrix3d inertia_kg_mm2 = Eigen::Matrix3d::Zero();  // about the centroid, scanner axes
};

// Bone density: between cancellous (~1.1 g/cm^3) and cortical (~1.9 g/cm^3) bone, for
// segmentations of whole bones.
inline constexpr double kBoneDensityKgPerMm3 = 1.5e-6;

// One pass over the label map; bones without voxels stay empty.
std::array<std::optional<MassProperties>, kBoneCount> BoneMassProperties(
    const LabelVolume& labels, double density_kg_per_mm3 = kBoneDensityKgPerMm3);

}  // namespace handkin
