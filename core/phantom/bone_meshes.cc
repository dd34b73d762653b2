#include "core/phantom/bone_meshes.h"

// Symbols defined by the generated bone_meshes_data.S (.incbin of each STL file).
#define HANDKIN_BONE_SYMBOLS(name)                        \
  extern "C" const uint8_t handkin_bone_##name##_begin[]; \
  extern "C" const uint8_t handkin_bone_##name##_end[];
HANDKIN_BONE_SYMBOLS(MC1)
HANDKIN_BONE_SYMBOLS(PP1)
HANDKIN_BONE_SYMBOLS(PD1)
HANDKIN_BONE_SYMBOLS(MC2)
HANDKIN_BONE_SYMBOLS(PP2)
HANDKIN_BONE_SYMBOLS(PM2)
HANDKIN_BONE_SYMBOLS(PD2)
HANDKIN_BONE_SYMBOLS(MC3)
HANDKIN_BONE_SYMBOLS(PP3)
HANDKIN_BONE_SYMBOLS(PM3)
HANDKIN_BONE_SYMBOLS(PD3)
HANDKIN_BONE_SYMBOLS(MC4)
HANDKIN_BONE_SYMBOLS(PP4)
HANDKIN_BONE_SYMBOLS(PM4)
HANDKIN_BONE_SYMBOLS(PD4)
HANDKIN_BONE_SYMBOLS(MC5)
HANDKIN_BONE_SYMBOLS(PP5)
HANDKIN_BONE_SYMBOLS(PM5)
HANDKIN_BONE_SYMBOLS(PD5)
#undef HANDKIN_BONE_SYMBOLS

namespace handkin {
namespace {

#define HANDKIN_BONE_SPAN(name) \
  std::span<const uint8_t>(handkin_bone_##name##_begin, handkin_bone_##name##_end)

}  // namespace

std::span<const uint8_t> EmbeddedBoneStl(Bone bone) {
  // In Bone order (default-label order).
  const std::span<const uint8_t> spans[kBoneCount] = {
      HANDKIN_BONE_SPAN(MC1), HANDKIN_BONE_SPAN(PP1), HANDKIN_BONE_SPAN(PD1),
      HANDKIN_BONE_SPAN(MC2), HANDKIN_BONE_SPAN(PP2), HANDKIN_BONE_SPAN(PM2),
      HANDKIN_BONE_SPAN(PD2), HANDKIN_BONE_SPAN(MC3), HANDKIN_BONE_SPAN(PP3),
      HANDKIN_BONE_SPAN(PM3), HANDKIN_BONE_SPAN(PD3), HANDKIN_BONE_SPAN(MC4),
      HANDKIN_BONE_SPAN(PP4), HANDKIN_BONE_SPAN(PM4), HANDKIN_BONE_SPAN(PD4),
      HANDKIN_BONE_SPAN(MC5), HANDKIN_BONE_SPAN(PP5), HANDKIN_BONE_SPAN(PM5),
      HANDKIN_BONE_SPAN(PD5)};
  return spans[Index(bone)];
}

StatusOr<TriangleMesh> LoadBoneMesh(Bone bone) {
  HANDKIN_ASSIGN_OR_RETURN(TriangleMesh mesh, ParseBinaryStl(EmbeddedBoneStl(bone)));
  mesh.Scale(1000.0);  // metres -> millimetres
  return mesh;
}

}  // namespace handkin
