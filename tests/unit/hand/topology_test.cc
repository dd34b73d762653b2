// The hand as a value: docs/design.md's bones, joints, names and default labels.
#include "core/hand/topology.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace handkin {
namespace {

TEST(Topology, NineteenBonesWithTheDefaultLabelsOfDesignMd) {
  ASSERT_EQ(AllBones().size(), 19u);
  const std::vector<std::string> expected = {"MC1", "PP1", "PD1", "MC2", "PP2", "PM2", "PD2",
                                             "MC3", "PP3", "PM3", "PD3", "MC4", "PP4", "PM4",
                                             "PD4", "MC5", "PP5", "PM5", "PD5"};
  for (int i = 0; i < kBoneCount; ++i) {
    EXPECT_EQ(AllBones()[i].name, expected[i]);
    EXPECT_EQ(AllBones()[i].default_label, i + 1);
    EXPECT_EQ(Index(AllBones()[i].bone), i);
  }
}

TEST(Topology, EighteenJointsBetweenTheBonesOfDesignMd) {
  ASSERT_EQ(AllJoints().size(), 18u);
  auto check = [](std::string_view joint, std::string_view parent, std::string_view child) {
    const auto j = JointFromName(joint);
    ASSERT_TRUE(j.has_value()) << joint;
    EXPECT_EQ(NameOf(InfoOf(*j).parent), parent) << joint;
    EXPECT_EQ(NameOf(InfoOf(*j).child), child) << joint;
  };
  check("CMC1", "MC2", "MC1");
  check("IMC3", "MC2", "MC3");
  check("IMC4", "MC3", "MC4");
  check("IMC5", "MC4", "MC5");
  check("MCP1", "MC1", "PP1");
  check("IP1", "PP1", "PD1");
  for (int k = 2; k <= 5; ++k) {
    const std::string n = std::to_string(k);
    check("MCP" + n, "MC" + n, "PP" + n);
    check("PIP" + n, "PP" + n, "PM" + n);
    check("DIP" + n, "PM" + n, "PD" + n);
  }
}

TEST(Topology, EveryBoneButTheRootHasExactlyOneParentJoint) {
  for (const auto& b : AllBones()) {
    int parents = 0;
    for (const auto& j : AllJoints()) parents += j.child == b.bone;
    EXPECT_EQ(parents, b.bone == kRootBone ? 0 : 1) << b.name;
  }
  EXPECT_FALSE(ParentJointOf(Bone::kMC2).has_value());
}

TEST(Topology, TreeOrderVisitsParentsBeforeChildren) {
  std::set<Bone> placed = {kRootBone};
  for (Joint j : JointsInTreeOrder()) {
    EXPECT_TRUE(placed.count(InfoOf(j).parent)) << NameOf(j);
    placed.insert(InfoOf(j).child);
  }
  EXPECT_EQ(placed.size(), 19u);
}

TEST(Topology, ChainsRunFromTheRoot) {
  auto names = [](const std::vector<Joint>& chain) {
    std::string s;
    for (Joint j : chain) s += std::string(NameOf(j)) + " ";
    return s;
  };
  EXPECT_EQ(names(ChainTo(Bone::kPD2)), "MCP2 PIP2 DIP2 ");
  EXPECT_EQ(names(ChainTo(Bone::kPD5)), "IMC3 IMC4 IMC5 MCP5 PIP5 DIP5 ");
  EXPECT_EQ(names(ChainTo(Bone::kPD1)), "CMC1 MCP1 IP1 ");
  EXPECT_TRUE(ChainTo(Bone::kMC2).empty());
  EXPECT_EQ(FingerBones(1).size(), 3u);
  EXPECT_EQ(FingerBones(4).size(), 4u);
}

TEST(Topology, NamesAreFoundIgnoringCaseAndBlanks) {
  EXPECT_EQ(BoneFromName(" pp2 "), Bone::kPP2);
  EXPECT_EQ(JointFromName("dip5"), Joint::kDIP5);
  EXPECT_FALSE(BoneFromName("PM1").has_value());  // the thumb has no middle phalanx
  EXPECT_FALSE(JointFromName("PIP1").has_value());
}

}  // namespace
}  // namespace handkin
