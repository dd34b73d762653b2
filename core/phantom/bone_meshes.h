// The 19 bone meshes of one right hand, built into the binary so that handkin needs no data
// files at run time. Source: the OpenSim model repository's arm26 hand geometry (CC BY 3.0,
// Holzbaur et al.); see core/phantom/bones/README.md.
//
// The meshes share one frame and form an assembled hand in a neutral posture: fingers
// extended along -y, the palm facing +x, the thumb on the +z (radial) side.
#pragma once

#include <cstdint>
#include <span>

#include "core/geometry/triangle_mesh.h"
#include "core/hand/topology.h"
#include "core/util/status.h"

namespace handkin {

// The binary STL as built in (coordinates in metres).
std::span<const uint8_t> EmbeddedBoneStl(Bone bone);

// The mesh in millimetres.
StatusOr<TriangleMesh> LoadBoneMesh(Bone bone);

}  // namespace handkin
