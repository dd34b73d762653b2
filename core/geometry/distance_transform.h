// The exact Euclidean distance transform of a voxel grid (Felzenszwalb & Huttenlocher,
// "Distance transforms of sampled functions", 2012): separable, linear time.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace handkin {

// For a grid of n[0] x n[1] x n[2] voxels (i fastest), the squared distance in voxel units
// from every voxel to the nearest voxel where `feature` is non-zero (1e20 if there is none).
std::vector<double> SquaredDistanceTransform(const std::vector<uint8_t>& feature,
                                             const std::array<int, 3>& n);

}  // namespace handkin
