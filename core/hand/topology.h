// The hand as a value: 19 bones, 18 joints (each between a proximal parent and a distal child
// bone, MC2 the root), their names and the default label values of docs/design.md.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

namespace handkin {

inline constexpr int kBoneCount = 19;
inline constexpr int kJointCount = 18;

// In default-label order: Bone b has default label static_cast<int>(b) + 1.
enum class Bone : uint8_t {
  kMC1,
  kPP1,
  kPD1,
  kMC2,
  kPP2,
  kPM2,
  kPD2,
  kMC3,
  kPP3,
  kPM3,
  kPD3,
  kMC4,
  kPP4,
  kPM4,
  kPD4,
  kMC5,
  kPP5,
  kPM5,
  kPD5,
};

// In docs/design.md's order.
enum class Joint : uint8_t {
  kCMC1,
  kIMC3,
  kIMC4,
  kIMC5,
  kMCP1,
  kIP1,
  kMCP2,
  kPIP2,
  kDIP2,
  kMCP3,
  kPIP3,
  kDIP3,
  kMCP4,
  kPIP4,
  kDIP4,
  kMCP5,
  kPIP5,
  kDIP5,
};

enum class BoneKind : uint8_t { kMetacarpal, kProximalPhalanx, kMiddlePhalanx, kDistalPhalanx };
enum class JointKind : uint8_t { kCMC, kIMC, kMCP, kPIP, kDIP, kIP };

struct BoneInfo {
  Bone bone;
  std::string_view name;  // "MC1"
  int default_label;      // 1..19
  int finger;             // 1 thumb .. 5 little finger
  BoneKind kind;
};

struct JointInfo {
  Joint joint;
  std::string_view name;  // "MCP2"
  Bone parent;            // proximal bone
  Bone child;             // distal bone
  int finger;
  JointKind kind;
};

inline constexpr int Index(Bone b) {
  return static_cast<int>(b);
}
inline constexpr int Index(Joint j) {
  return static_cast<int>(j);
}

std::span<const BoneInfo, kBoneCount> AllBones();
std::span<const JointInfo, kJointCount> AllJoints();
const BoneInfo& InfoOf(Bone b);
const JointInfo& InfoOf(Joint j);
std::string_view NameOf(Bone b);
std::string_view NameOf(Joint j);
// The class in the plural, as reports group bones: "metacarpals", "proximal phalanges", ...
std::string_view NameOf(BoneKind kind);

// Case-insensitive, surrounding blanks ignored ("pp2 " -> PP2).
std::optional<Bone> BoneFromName(std::string_view name);
std::optional<Joint> JointFromName(std::string_view name);

inline constexpr Bone kRootBone = Bone::kMC2;

// The joint whose child is b; nullopt for the root MC2.
std::optional<Joint> ParentJointOf(Bone b);
// Joints whose parent is b, in enum order.
std::vector<Joint> ChildJointsOf(Bone b);
// Joints ordered so that every joint's parent bone is the root or the child of an earlier
// joint: the order in which forward kinematics can run.
std::span<const Joint, kJointCount> JointsInTreeOrder();
// The joints from the root out to bone b (empty for the root).
std::vector<Joint> ChainTo(Bone b);
// The bones of one finger from proximal to distal (thumb: MC1, PP1, PD1).
std::vector<Bone> FingerBones(int finger);

}  // namespace handkin
