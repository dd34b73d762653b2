// A coarser, smoother copy of a grey image: the top of a two-level pyramid, for image metrics
// whose basin must be wide (a search that starts millimetres off) before they are sharpened.
#pragma once

#include "core/volume/volume.h"

namespace handkin {

// Blocks of about `voxel_mm` (a whole number of voxels along each axis, at least one) averaged
// into one voxel, then smoothed by [1 2 1] / 4 along each axis. The grid keeps the image's
// orientation; each coarse voxel sits at the centre of its block. A partial block at a far
// face is dropped.
GreyVolume Coarsened(const GreyVolume& image, double voxel_mm);

}  // namespace handkin
