// The eight joint types of the paper (Fig. 6), simplest first.
//
//   1a    hinge: one axis
//   2cia  hinge with coupled longitudinal rotation: two orthogonal intersecting axes (the
//         hinge and the bone's long axis), one coordinate q,
//         R = rot(a1, q) rot(a2, c q) with the coupling c fitted
//   2oia  two orthogonal intersecting axes (condyloid)
//   2ia   two oblique intersecting axes
//   2ona  two orthogonal non-intersecting axes (saddle)
//   2na   two oblique non-intersecting axes
//   3oia  three orthogonal intersecting axes (ball)
//   3ona  three orthogonal non-intersecting axes (saddle plus pivot)
//
// "Fewer axes are simpler than more, intersecting simpler than non-intersecting, orthogonal
// simpler than oblique": the enum order is that order, and model selection takes the first
// type that meets the limits.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

namespace handkin {

enum class JointType : uint8_t { k1a, k2cia, k2oia, k2ia, k2ona, k2na, k3oia, k3ona };
inline constexpr int kJointTypeCount = 8;

struct JointTypeInfo {
  JointType type;
  std::string_view name;  // "2oia"
  int axes;               // number of rotation axes
  int dof;                // number of coordinates (2cia: 1)
  bool orthogonal;        // axes constrained to be mutually orthogonal
  bool intersecting;      // all axes pass through one point (eq. 14); else eq. 15
  bool coupled;           // the second axis turns with c times the first's angle
};

std::span<const JointTypeInfo, kJointTypeCount> AllJointTypes();
const JointTypeInfo& InfoOf(JointType type);
std::string_view NameOf(JointType type);
std::optional<JointType> JointTypeFromName(std::string_view name);

}  // namespace handkin
