#include "core/kinematics/joint_type.h"

#include <array>

namespace handkin {
namespace {

constexpr std::array<JointTypeInfo, kJointTypeCount> kTypes = {{
    {JointType::k1a, "1a", 1, 1, true, true, false},
    {JointType::k2cia, "2cia", 2, 1, true, true, true},
    {JointType::k2oia, "2oia", 2, 2, true, true, false},
    {JointType::k2ia, "2ia", 2, 2, false, true, false},
    {JointType::k2ona, "2ona", 2, 2, true, false, false},
    {JointType::k2na, "2na", 2, 2, false, false, false},
    {JointType::k3oia, "3oia", 3, 3, true, true, false},
    {JointType::k3ona, "3ona", 3, 3, true, false, false},
}};

}  // namespace

std::span<const JointTypeInfo, kJointTypeCount> AllJointTypes() {
  return kTypes;
}
const JointTypeInfo& InfoOf(JointType type) {
  return kTypes[static_cast<int>(type)];
}
std::string_view NameOf(JointType type) {
  return InfoOf(type).name;
}

std::optional<JointType> JointTypeFromName(std::string_view name) {
  for (const auto& t : kTypes) {
    if (t.name == name) return t.type;
  }
  return std::nullopt;
}

}  // namespace handkin
