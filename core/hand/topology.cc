#include "core/hand/topology.h"

#include <algorithm>
#include <cctype>

namespace handkin {
namespace {

using B = Bone;
using K = BoneKind;
constexpr std::array<BoneInfo, kBoneCount> kBones = {{
    {B::kMC1, "MC1", 1, 1, K::kMetacarpal},       {B::kPP1, "PP1", 2, 1, K::kProximalPhalanx},
    {B::kPD1, "PD1", 3, 1, K::kDistalPhalanx},    {B::kMC2, "MC2", 4, 2, K::kMetacarpal},
    {B::kPP2, "PP2", 5, 2, K::kProximalPhalanx},  {B::kPM2, "PM2", 6, 2, K::kMiddlePhalanx},
    {B::kPD2, "PD2", 7, 2, K::kDistalPhalanx},    {B::kMC3, "MC3", 8, 3, K::kMetacarpal},
    {B::kPP3, "PP3", 9, 3, K::kProximalPhalanx},  {B::kPM3, "PM3", 10, 3, K::kMiddlePhalanx},
    {B::kPD3, "PD3", 11, 3, K::kDistalPhalanx},   {B::kMC4, "MC4", 12, 4, K::kMetacarpal},
    {B::kPP4, "PP4", 13, 4, K::kProximalPhalanx}, {B::kPM4, "PM4", 14, 4, K::kMiddlePhalanx},
    {B::kPD4, "PD4", 15, 4, K::kDistalPhalanx},   {B::kMC5, "MC5", 16, 5, K::kMetacarpal},
    {B::kPP5, "PP5", 17, 5, K::kProximalPhalanx}, {B::kPM5, "PM5", 18, 5, K::kMiddlePhalanx},
    {B::kPD5, "PD5", 19, 5, K::kDistalPhalanx},
}};

using J = Joint;
using JK = JointKind;
constexpr std::array<JointInfo, kJointCount> kJoints = {{
    {J::kCMC1, "CMC1", B::kMC2, B::kMC1, 1, JK::kCMC},
    {J::kIMC3, "IMC3", B::kMC2, B::kMC3, 3, JK::kIMC},
    {J::kIMC4, "IMC4", B::kMC3, B::kMC4, 4, JK::kIMC},
    {J::kIMC5, "IMC5", B::kMC4, B::kMC5, 5, JK::kIMC},
    {J::kMCP1, "MCP1", B::kMC1, B::kPP1, 1, JK::kMCP},
    {J::kIP1, "IP1", B::kPP1, B::kPD1, 1, JK::kIP},
    {J::kMCP2, "MCP2", B::kMC2, B::kPP2, 2, JK::kMCP},
    {J::kPIP2, "PIP2", B::kPP2, B::kPM2, 2, JK::kPIP},
    {J::kDIP2, "DIP2", B::kPM2, B::kPD2, 2, JK::kDIP},
    {J::kMCP3, "MCP3", B::kMC3, B::kPP3, 3, JK::kMCP},
    {J::kPIP3, "PIP3", B::kPP3, B::kPM3, 3, JK::kPIP},
    {J::kDIP3, "DIP3", B::kPM3, B::kPD3, 3, JK::kDIP},
    {J::kMCP4, "MCP4", B::kMC4, B::kPP4, 4, JK::kMCP},
    {J::kPIP4, "PIP4", B::kPP4, B::kPM4, 4, JK::kPIP},
    {J::kDIP4, "DIP4", B::kPM4, B::kPD4, 4, JK::kDIP},
    {J::kMCP5, "MCP5", B::kMC5, B::kPP5, 5, JK::kMCP},
    {J::kPIP5, "PIP5", B::kPP5, B::kPM5, 5, JK::kPIP},
    {J::kDIP5, "DIP5", B::kPM5, B::kPD5, 5, JK::kDIP},
}};

// docs/design.md's joint order is already a tree order: every parent bone is MC2 or the child of
// an earlier joint.
constexpr std::array<Joint, kJointCount> kTreeOrder = [] {
  std::array<Joint, kJointCount> order{};
  for (int i = 0; i < kJointCount; ++i) order[i] = kJoints[i].joint;
  return order;
}();

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::toupper(static_cast<unsigned char>(x)) ==
                  std::toupper(static_cast<unsigned char>(y));
         });
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

}  // namespace

std::span<const BoneInfo, kBoneCount> AllBones() {
  return kBones;
}
std::span<const JointInfo, kJointCount> AllJoints() {
  return kJoints;
}
const BoneInfo& InfoOf(Bone b) {
  return kBones[Index(b)];
}
const JointInfo& InfoOf(Joint j) {
  return kJoints[Index(j)];
}
std::string_view NameOf(BoneKind kind) {
  switch (kind) {
    case BoneKind::kMetacarpal: return "metacarpals";
    case BoneKind::kProximalPhalanx: return "proximal phalanges";
    case BoneKind::kMiddlePhalanx: return "middle phalanges";
    case BoneKind::kDistalPhalanx: return "distal phalanges";
  }
  return "bones";
}

std::string_view NameOf(Bone b) {
  return InfoOf(b).name;
}
std::string_view NameOf(Joint j) {
  return InfoOf(j).name;
}

std::optional<Bone> BoneFromName(std::string_view name) {
  name = Trim(name);
  for (const auto& b : kBones) {
    if (EqualsIgnoreCase(b.name, name)) return b.bone;
  }
  return std::nullopt;
}

std::optional<Joint> JointFromName(std::string_view name) {
  name = Trim(name);
  for (const auto& j : kJoints) {
    if (EqualsIgnoreCase(j.name, name)) return j.joint;
  }
  return std::nullopt;
}

std::optional<Joint> ParentJointOf(Bone b) {
  for (const auto& j : kJoints) {
    if (j.child == b) return j.joint;
  }
  return std::nullopt;
}

std::vector<Joint> ChildJointsOf(Bone b) {
  std::vector<Joint> out;
  for (const auto& j : kJoints) {
    if (j.parent == b) out.push_back(j.joint);
  }
  return out;
}

std::span<const Joint, kJointCount> JointsInTreeOrder() {
  return kTreeOrder;
}

std::vector<Joint> ChainTo(Bone b) {
  std::vector<Joint> chain;
  for (auto j = ParentJointOf(b); j; j = ParentJointOf(InfoOf(*j).parent)) chain.push_back(*j);
  std::reverse(chain.begin(), chain.end());
  return chain;
}

std::vector<Bone> FingerBones(int finger) {
  std::vector<Bone> out;
  for (const auto& b : kBones) {
    if (b.finger == finger) out.push_back(b.bone);
  }
  return out;
}

}  // namespace handkin
