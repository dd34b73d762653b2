// Small synthetic volumes for tests of the readers and writers.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/volume/grid.h"

namespace handkin::testing {

// A grid with rotated, anisotropic axes and an origin away from 0, so that any mistake in
// reading orientation shows.
Grid ObliqueGrid(const std::array<int64_t, 3>& dims = {24, 20, 16});

// Label values: voxel (i, j, k) belongs to value v if it lies in the v-th of `count` slabs
// along i (a checkerboard of bones), with 0 on the border.
std::vector<int64_t> SlabLabels(const Grid& grid, int count);

// Reads or patches bytes of a file in place (for headers crafted to be bad).
void PatchBytes(const std::string& path, size_t offset, const void* bytes, size_t n);
template <typename T>
void Patch(const std::string& path, size_t offset, T value) {
  PatchBytes(path, offset, &value, sizeof(T));
}

}  // namespace handkin::testing
