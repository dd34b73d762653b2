// Bone names as segmentation tools and labs write them, matched to the model's 19 bones.
//
// Accepted, in any case and with any punctuation: handkin's codes ("PP2", "MC1", also "DP2"
// and "MP3" for distal and middle phalanges); a bone kind and a finger in either order -
// kinds "metacarpal" (metacarpale, metacarpus, MC), "proximal phalanx" (proximalis, prox),
// "middle phalanx" (media, intermediate, mid), "distal phalanx" (distalis, dist, ungual);
// fingers by number (2, 2nd, second, II, digit 2, D2, digiti II), by name (thumb/pollex,
// index, middle/long/medius, ring/anularis, little/small/pinky/minimus). Side words (left,
// right, L, R, lt, rt, sinister, dexter) are ignored, so "R_PP2" and "Left index proximal
// phalanx" both match. "middle" is the finger when another kind is named ("middle finger
// proximal phalanx"), the phalanx when a finger is ("middle phalanx 3").
//
// A name with words of other structures (carpal bones, radius, ulna, sesamoid, skin, tendon,
// ...) or with no bone word at all ("Segment_1", "MCP2") is no bone. A name that names a bone kind
// but no finger, two fingers or two kinds, or a bone the model does not have (the thumb's middle
// phalanx) is ambiguous: the caller must not guess.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "core/hand/topology.h"

namespace handkin {

struct BoneNameMatch {
  enum class Kind { kBone, kNotABone, kAmbiguous };
  Kind kind = Kind::kNotABone;
  std::optional<Bone> bone;  // kBone only
  std::string why;           // kNotABone, kAmbiguous: for the person who wrote the name
};

BoneNameMatch MatchBoneName(std::string_view name);

}  // namespace handkin
