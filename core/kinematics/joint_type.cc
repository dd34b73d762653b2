#include "core/kinematics/joint_type.h"

#include <array>

#include "core/kinematics/joint_types/joint_type_entries.h"

namespace handkin {
namespace {

// In JointType's order (checked by tests/unit/kinematics/joint_type_table_test.cc).
const std::array<const JointTypeInfo*, kJointTypeCount> kTypes = {
    &kHinge1a,    &kCoupledHinge2cia, &kCondyloid2oia, &kObliqueCondyloid2ia,
    &kSaddle2ona, &kObliqueSaddle2na, &kBall3oia,      &kSaddlePivot3ona,
};

}  // namespace

std::span<const JointTypeInfo* const, kJointTypeCount> AllJointTypes() {
  return kTypes;
}

const JointTypeInfo& InfoOf(JointType type) {
  return *kTypes[static_cast<int>(type)];
}

std::string_view NameOf(JointType type) {
  return InfoOf(type).name;
}

std::optional<JointType> JointTypeFromName(std::string_view name) {
  for (const JointTypeInfo* t : kTypes) {
    if (t->name == name) return t->type;
  }
  return std::nullopt;
}

}  // namespace handkin
