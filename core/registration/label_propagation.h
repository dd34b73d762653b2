// Propagated segmentations: the reference posture's label map carried, bone by bone, by each
// bone's motion onto another posture's grid - what a lab checks (or corrects) in 3D Slicer or
// ITK-SNAP when only the reference posture was segmented by hand (issue 18).
//
// Every voxel of the target grid is mapped back into the reference posture by the inverse of
// each bone's motion, and the bone's mask is interpolated there (trilinearly, its voxels 1 and
// the rest 0). A voxel belongs to a bone whose value reaches one half; where two bones reach
// it (their motions make them overlap: a squeezed joint, or a wrong pose), the one with the
// higher value wins - at a boundary, the bone that covers more of the voxel - and a tie goes
// to the bone first in the enum order. Voxels no bone reaches are background: the gaps between
// bones stay what the reference posture had.
#pragma once

#include <array>
#include <optional>

#include "core/geometry/rigid_transform.h"
#include "core/hand/topology.h"
#include "core/util/parallel.h"
#include "core/volume/volume.h"

namespace handkin {

// One motion per bone (reference -> posture), nullopt where the bone has none (discarded, or
// not segmented): such a bone is left out of the result.
using BoneMotions = std::array<std::optional<RigidTransform>, kBoneCount>;

// `reference`'s bones carried by `motions` onto `grid`. Bones run in parallel.
LabelVolume PropagateLabels(const LabelVolume& reference, const BoneMotions& motions,
                            const Grid& grid, ParallelFor& parallel);

// The Dice coefficient 2|A n B| / (|A| + |B|) of every bone between two label maps on one
// grid; nullopt where neither has the bone.
std::array<std::optional<double>, kBoneCount> DiceByBone(const LabelVolume& a,
                                                         const LabelVolume& b);

}  // namespace handkin
