// What one coordinate of a joint does: flexion (positive: the distal bone toward the palm),
// abduction (positive: toward the radial side, the thumb's), or rotation about the distal
// bone's long axis. Names coordinates ("MCP2_flexion") and orients ranges of motion.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

namespace handkin {

enum class MotionRole : uint8_t { kFlexion, kAbduction, kRotation };

std::string_view NameOf(MotionRole role);
std::optional<MotionRole> MotionRoleFromName(std::string_view name);

}  // namespace handkin
