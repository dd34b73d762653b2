#include "core/hand/label_mapping.h"

#include <gtest/gtest.h>

namespace handkin {
namespace {

TEST(LabelMapping, DefaultMapsEveryBoneToItsDesignMdValue) {
  const LabelMapping m = LabelMapping::Default();
  EXPECT_EQ(m.size(), 19);
  EXPECT_EQ(m.LabelOf(Bone::kMC1), 1);
  EXPECT_EQ(m.LabelOf(Bone::kPD5), 19);
  EXPECT_EQ(m.BoneOf(4), Bone::kMC2);
  EXPECT_FALSE(m.BoneOf(0).has_value());
  EXPECT_FALSE(m.BoneOf(20).has_value());
}

TEST(LabelMapping, ParsesAnOverrideThatReplacesTheDefault) {
  auto m = LabelMapping::Parse("MC2:100, pp2 : 7,PM2:3000");
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->size(), 3);
  EXPECT_EQ(m->LabelOf(Bone::kPP2), 7);
  EXPECT_EQ(m->BoneOf(3000), Bone::kPM2);
  EXPECT_FALSE(m->Contains(Bone::kMC1));
  EXPECT_EQ(m->ToString(), "MC2:100,PP2:7,PM2:3000");
  EXPECT_EQ(*LabelMapping::Parse(m->ToString()), *m);
  EXPECT_EQ(*LabelMapping::Parse(LabelMapping::Default().ToString()), LabelMapping::Default());
}

TEST(LabelMapping, RefusesBadMappingsWithAClearReason) {
  for (const char* bad : {"", "MC1", "XX1:3", "MC1:0", "MC1:-2", "MC1:1.5", "MC1:1,MC1:2",
                          "MC1:1,PP1:1", "MC1:1,,PP1:2", "MC1:65536", "MC1:99999999999999999999"}) {
    auto m = LabelMapping::Parse(bad);
    ASSERT_FALSE(m.ok()) << bad;
    EXPECT_EQ(m.status().reason(), "labels-mapping-invalid") << bad;
    EXPECT_FALSE(m.status().message().empty());
  }
}

// A label specification: the mapping and what other values are; each value one thing.
TEST(LabelSpec, RefusesAValueThatIsABoneAndAnotherStructure) {
  for (const char* bad : {"MC2:1;other=1", "MC2:4,PP2:5;other=25,5", "MC2:4;other = background",
                          "MC2:4;otherbackground", "MC2:4;MC3:5", "other=70000"}) {
    const auto spec = LabelSpec::Parse(bad);
    ASSERT_FALSE(spec.ok()) << bad;
    EXPECT_EQ(spec.status().reason(), "labels-mapping-invalid") << bad;
  }
  EXPECT_EQ(LabelSpec::Parse("MC2:4;other=25,26")->ToString(), "MC2:4;other=25,26");
  EXPECT_EQ(LabelSpec::Parse("MC2:65535")->ToString(), "MC2:65535");
}

}  // namespace
}  // namespace handkin
