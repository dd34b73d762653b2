// Propagated segmentations (label_propagation.h) and the coarse pyramid level the image search
// scores on (resampling.h); the image search's options (image_search.h).
#include "core/registration/label_propagation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/geometry/rotation.h"
#include "core/registration/image_registration.h"
#include "core/registration/image_search.h"
#include "core/volume/resampling.h"

namespace handkin {
namespace {

// A 30^3 grid of 0.5 mm voxels with two boxes: MC2 and PP2.
LabelVolume TwoBoxes() {
  LabelVolume v;
  v.grid =
      Grid::AxisAligned({30, 30, 30}, Eigen::Vector3d::Constant(0.5), Eigen::Vector3d(1, 2, 3));
  v.bone_codes.assign(30 * 30 * 30, 0);
  for (int k = 5; k < 15; ++k)
    for (int j = 5; j < 12; ++j)
      for (int i = 5; i < 10; ++i)
        v.bone_codes[v.grid.Linear(i, j, k)] = LabelVolume::CodeOf(Bone::kMC2);
  for (int k = 16; k < 24; ++k)
    for (int j = 5; j < 12; ++j)
      for (int i = 5; i < 10; ++i)
        v.bone_codes[v.grid.Linear(i, j, k)] = LabelVolume::CodeOf(Bone::kPP2);
  return v;
}

TEST(PropagateLabels, IdentityMotionsGiveTheLabelMapBack) {
  const LabelVolume v = TwoBoxes();
  BoneMotions m;
  m[Index(Bone::kMC2)] = RigidTransform::Identity();
  m[Index(Bone::kPP2)] = RigidTransform::Identity();
  const LabelVolume p = PropagateLabels(v, m, v.grid, Serial());
  EXPECT_EQ(p.bone_codes, v.bone_codes);
  const auto dice = DiceByBone(p, v);
  EXPECT_DOUBLE_EQ(*dice[Index(Bone::kMC2)], 1.0);
  EXPECT_FALSE(dice[Index(Bone::kPD5)].has_value());  // in neither map
}

TEST(PropagateLabels, EachBoneMovesByItsOwnMotionAndABoneWithoutOneIsLeftOut) {
  const LabelVolume v = TwoBoxes();
  BoneMotions m;
  m[Index(Bone::kMC2)] = RigidTransform{Eigen::Matrix3d::Identity(), Eigen::Vector3d(1.5, 0, 0)};
  const LabelVolume p = PropagateLabels(v, m, v.grid, Serial());
  EXPECT_EQ(p.voxel_counts[Index(Bone::kPP2)], 0);
  EXPECT_EQ(p.voxel_counts[Index(Bone::kMC2)], 5 * 7 * 10);
  // 1.5 mm is three voxels along i.
  EXPECT_EQ(p.bone_codes[p.grid.Linear(8, 6, 6)], LabelVolume::CodeOf(Bone::kMC2));
  EXPECT_EQ(p.bone_codes[p.grid.Linear(12, 6, 6)], LabelVolume::CodeOf(Bone::kMC2));
  EXPECT_EQ(p.bone_codes[p.grid.Linear(7, 6, 6)], 0);
  EXPECT_EQ(p.bone_codes[p.grid.Linear(13, 6, 6)], 0);
}

TEST(PropagateLabels, WhereTwoBonesOverlapEachVoxelGoesToOneOfThem) {
  const LabelVolume v = TwoBoxes();
  BoneMotions m;
  m[Index(Bone::kMC2)] = RigidTransform::Identity();
  // PP2 pushed 2 mm (four slices) into MC2: three slices of 5 x 7 voxels overlap.
  m[Index(Bone::kPP2)] = RigidTransform{Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -2)};
  const LabelVolume p = PropagateLabels(v, m, v.grid, Serial());
  EXPECT_EQ(p.voxel_counts[Index(Bone::kMC2)] + p.voxel_counts[Index(Bone::kPP2)], 350 + 280 - 105);
  EXPECT_EQ(p.bone_codes[p.grid.Linear(7, 8, 18)], LabelVolume::CodeOf(Bone::kPP2));
  EXPECT_EQ(p.bone_codes[p.grid.Linear(7, 8, 10)], LabelVolume::CodeOf(Bone::kMC2));
  EXPECT_EQ(p.bone_codes[p.grid.Linear(7, 8, 21)], 0);  // where PP2 was
}

TEST(Coarsened, AveragesBlocksAndKeepsTheScannerPlaceOfTheImage) {
  GreyVolume g;
  g.grid =
      Grid::AxisAligned({40, 20, 10}, Eigen::Vector3d::Constant(0.4), Eigen::Vector3d(5, 0, -3));
  g.values.resize(40 * 20 * 10);
  for (int k = 0; k < 10; ++k)
    for (int j = 0; j < 20; ++j)
      for (int i = 0; i < 40; ++i) g.values[g.grid.Linear(i, j, k)] = static_cast<float>(i);
  const GreyVolume c = Coarsened(g, 1.6);                      // blocks of 4
  EXPECT_EQ(c.grid.dims, (std::array<int64_t, 3>{10, 5, 2}));  // the partial block of k dropped
  EXPECT_TRUE(c.grid.Spacing().isApprox(Eigen::Vector3d::Constant(1.6)));
  // A linear ramp stays a ramp where smoothing sees both neighbours: the block centre's value.
  const Eigen::Vector3d centre = c.grid.IndexToScanner(Eigen::Vector3d(4, 2, 1));
  const Eigen::Vector3d fine = g.grid.ScannerToIndex(centre);
  EXPECT_NEAR(c.values[c.grid.Linear(4, 2, 1)], fine.x(), 1e-4);
}

// Whether options changed by `change` are refused, with a reason.
template <typename Options, typename Change>
bool Refused(Change change) {
  Options o;
  change(o);
  std::string reason;
  return !o.IsValid(&reason) && !reason.empty();
}

// The search's options say what is wrong with them before any image is read.
TEST(ImageSearchOptions, RefuseWhatCannotBeSearchedWith) {
  std::string why;
  EXPECT_TRUE(ImageSearchOptions().IsValid(&why)) << why;
  const auto refused = [](auto change) { return Refused<ImageSearchOptions>(change); };
  EXPECT_TRUE(refused([](ImageSearchOptions& o) { o.joint_slack_mm = -1; }));
  EXPECT_TRUE(refused([](ImageSearchOptions& o) { o.joint_weight = 11; }));
  EXPECT_TRUE(refused([](ImageSearchOptions& o) { o.joint_weight = std::nan(""); }));
  EXPECT_TRUE(refused([](ImageSearchOptions& o) { o.coarse_voxel_mm = 0; }));
  EXPECT_TRUE(refused([](ImageSearchOptions& o) { o.joint_coarse_voxel_mm = 0; }));
  EXPECT_TRUE(refused([](ImageSearchOptions& o) { o.joint_coarse_neighbourhood_mm = 11; }));
  EXPECT_TRUE(refused([](ImageSearchOptions& o) { o.refine_candidates = 0; }));
  EXPECT_TRUE(refused([](ImageSearchOptions& o) { o.swing_step_deg = 0.1; }));
  EXPECT_FALSE(refused([](ImageSearchOptions& o) { o.joint_slack_mm = 0; })) << "0: no prior";
}

// The same for registration into images as a whole.
TEST(ImageRegistrationOptions, RefuseWhatCannotBeRegisteredWith) {
  std::string why;
  EXPECT_TRUE(ImageRegistrationOptions().IsValid(&why)) << why;
  const auto refused = [](auto change) { return Refused<ImageRegistrationOptions>(change); };
  EXPECT_TRUE(refused([](ImageRegistrationOptions& o) { o.passes = 0; }));
  EXPECT_TRUE(refused([](ImageRegistrationOptions& o) { o.min_ncc_share = 1.5; }));
  EXPECT_TRUE(refused([](ImageRegistrationOptions& o) { o.image_choice_margin = -0.1; }));
  EXPECT_TRUE(refused([](ImageRegistrationOptions& o) { o.image_choice_margin = std::nan(""); }));
  EXPECT_TRUE(refused([](ImageRegistrationOptions& o) { o.search.refine_candidates = 0; }));
  EXPECT_FALSE(refused([](ImageRegistrationOptions& o) { o.image_choice_margin = 0; }));
}

}  // namespace
}  // namespace handkin
