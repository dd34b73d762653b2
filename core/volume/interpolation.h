// Grey values between voxel centres, at continuous voxel coordinates (i, j, k).
#pragma once

#include <Eigen/Core>

#include "core/volume/volume.h"

namespace handkin {

// Tricubic (Catmull-Rom), clamped at the grid's faces. On coarse grids trilinear interpolation
// bends an edge toward the voxel lattice, which lies differently against a bone in every scan;
// the cubic keeps it where it is (the reason the phantom's scanner interpolates so, too). Its
// gradient is continuous, which an optimiser of an image metric needs.
double SampleCubic(const GreyVolume& image, const Eigen::Vector3d& ijk);

// Trilinear, clamped at the grid's faces: a quarter of the cubic's cost, for coarse searches.
double SampleLinear(const GreyVolume& image, const Eigen::Vector3d& ijk);

}  // namespace handkin
