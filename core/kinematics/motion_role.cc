#include "core/kinematics/motion_role.h"

namespace handkin {

std::string_view NameOf(MotionRole role) {
  switch (role) {
    case MotionRole::kFlexion: return "flexion";
    case MotionRole::kAbduction: return "abduction";
    case MotionRole::kRotation: return "rotation";
  }
  return "unknown";
}

std::optional<MotionRole> MotionRoleFromName(std::string_view name) {
  for (MotionRole r : {MotionRole::kFlexion, MotionRole::kAbduction, MotionRole::kRotation}) {
    if (NameOf(r) == name) return r;
  }
  return std::nullopt;
}

}  // namespace handkin
