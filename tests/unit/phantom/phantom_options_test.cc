// The phantom's options for hard cases: bones scaled about their base with the bones beyond
// them following, anisotropic grids, thick and thin segmentations.
#include <gtest/gtest.h>

#include "core/phantom/phantom.h"
#include "core/util/thread_pool.h"

namespace handkin {
namespace {

HandModel Model(const HandModelOptions& o) {
  ThreadPool pool(2);
  auto m = HandModel::Build(o, pool);
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return std::move(*m);
}

TEST(PhantomOptions, AScaledBoneShrinksAboutItsBaseAndTheFingerStaysClosed) {
  HandModelOptions plain;
  plain.sdf_spacing_mm = 0.5;
  HandModelOptions small = plain;
  small.bone_scale[Index(Bone::kPM5)] = 0.7;
  const HandModel a = Model(plain), b = Model(small);
  const BoneShape &pm_a = a.bone(Bone::kPM5), &pm_b = b.bone(Bone::kPM5);
  EXPECT_NEAR(pm_b.volume_mm3 / pm_a.volume_mm3, 0.343, 0.03);
  EXPECT_NEAR(pm_b.length_mm / pm_a.length_mm, 0.7, 0.02);
  EXPECT_LT((pm_b.proximal_end - pm_a.proximal_end).norm(), 0.3);
  // PD5 moved with PM5's head and kept its size; PP5 did not move.
  const BoneShape &pd_a = a.bone(Bone::kPD5), &pd_b = b.bone(Bone::kPD5);
  EXPECT_NEAR(pd_b.volume_mm3 / pd_a.volume_mm3, 1.0, 0.02);
  EXPECT_NEAR((pd_b.centroid - pd_a.centroid).norm(), 0.3 * pm_a.length_mm, 0.5);
  EXPECT_LT((b.bone(Bone::kPP5).centroid - a.bone(Bone::kPP5).centroid).norm(), 1e-9);
  // The DIP axis moved with the head it passes through.
  EXPECT_GT(
      (b.joint(Joint::kDIP5).axes.axes[0].point - a.joint(Joint::kDIP5).axes.axes[0].point).norm(),
      0.2 * pm_a.length_mm);
}

TEST(PhantomOptions, RejectsScalesOutsideTheirRange) {
  HandModelOptions o;
  o.bone_scale[Index(Bone::kPD5)] = 0.1;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("PD5"), std::string::npos) << why;
}

struct ScanCase {
  Eigen::Vector3d voxel;
  double offset_mm;
};

Scan ScanOf(const HandModel& model, const ScanCase& c) {
  ScanOptions s;
  s.voxel_mm = c.voxel;
  s.acquisition_voxel_mm = c.voxel;
  s.segmentation_offset_mm = c.offset_mm;
  s.image = false;
  const std::vector<Bone> bones = {Bone::kPP3};
  std::array<RigidTransform, kBoneCount> poses;
  return SimulateScan(model, poses, bones, s, 7);
}

TEST(PhantomOptions, AnisotropicGridsAndSegmentationOffsets) {
  HandModelOptions mo;
  mo.sdf_spacing_mm = 0.3;
  const HandModel model = Model(mo);
  const Scan iso = ScanOf(model, {Eigen::Vector3d::Constant(0.5), 0.0});
  const Scan aniso = ScanOf(model, {Eigen::Vector3d(0.4, 0.4, 0.8), 0.0});
  EXPECT_TRUE(aniso.grid.Spacing().isApprox(Eigen::Vector3d(0.4, 0.4, 0.8), 1e-9));
  // The same bone covers the same volume on either grid (within the segmenter's noise).
  const double v_iso = iso.voxel_counts[Index(Bone::kPP3)] * iso.grid.VoxelVolume();
  const double v_aniso = aniso.voxel_counts[Index(Bone::kPP3)] * aniso.grid.VoxelVolume();
  EXPECT_NEAR(v_aniso / v_iso, 1.0, 0.08);
  // A thick segmenter labels more, a thin one less.
  const Scan thick = ScanOf(model, {Eigen::Vector3d::Constant(0.5), 0.3});
  const Scan thin = ScanOf(model, {Eigen::Vector3d::Constant(0.5), -0.3});
  EXPECT_GT(thick.voxel_counts[Index(Bone::kPP3)], 1.1 * iso.voxel_counts[Index(Bone::kPP3)]);
  EXPECT_LT(thin.voxel_counts[Index(Bone::kPP3)], 0.9 * iso.voxel_counts[Index(Bone::kPP3)]);
}

}  // namespace
}  // namespace handkin
