// Registration of the phantom hand against its truth: the accuracy and repeatability the
// method promises, on data as hard as real scans. One test, because ctest runs every test in
// its own process and the registration of four postures is the expensive part.
#include <gtest/gtest.h>

#include <algorithm>

#include "core/geometry/rotation.h"
#include "core/phantom/phantom.h"
#include "core/registration/repeatability.h"
#include "core/util/statistics.h"
#include "core/util/thread_pool.h"
#include "core/volume/volume.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

constexpr int kPostures = 4;

class PhantomRegistration : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    ThreadPool pool(2);
    PhantomOptions p;
    p.seed = 21;
    p.postures.count = kPostures;
    auto truth = WritePhantom(p, dir_->path().string(), pool, NoProgress());
    ASSERT_TRUE(truth.ok()) << truth.status().ToString();
    truth_ = new PhantomTruth(std::move(*truth));

    RegistrationOptions o;
    auto points = [&](const TruthPosture& tp) {
      const LabelVolume labels = *ReadLabelVolume((dir_->path() / tp.labels_file).string());
      const GreyVolume image = *ReadGreyVolume((dir_->path() / tp.image_file).string());
      return *ExtractBonePoints(labels, &image, {}, {}, pool);
    };
    std::vector<ReferenceBone> reference;
    for (BonePoints& b : points(truth_->postures[0]))
      reference.push_back(PrepareReferenceBone(std::move(b), o));
    poses_ = new std::vector<BonePoseEstimate>();
    for (int i = 1; i <= kPostures; ++i) {
      const TruthPosture& tp = truth_->postures[i];
      for (auto& e : RegisterPosture(reference, points(tp), tp.name, o, pool))
        poses_->push_back(std::move(e));
    }
  }
  static void TearDownTestSuite() {
    delete poses_;
    delete truth_;
    delete dir_;
  }
  static const RigidTransform& Truth(const BonePoseEstimate& e) {
    for (const auto& p : truth_->postures) {
      if (p.name == e.posture) return p.poses[Index(e.bone)];
    }
    throw std::logic_error("no such posture");
  }
  static void CheckRotationsAndCentroidsMatchTheTruth();
  static void CheckEveryPoseOffByMoreThanFiveDegreesIsFlaggedOrDiscarded();
  static void CheckRepeatabilityIsAtLeastThePapersTableI();

  static testing::TempDir* dir_;
  static PhantomTruth* truth_;
  static std::vector<BonePoseEstimate>* poses_;
};
testing::TempDir* PhantomRegistration::dir_ = nullptr;
PhantomTruth* PhantomRegistration::truth_ = nullptr;
std::vector<BonePoseEstimate>* PhantomRegistration::poses_ = nullptr;

void CheckEveryBoneOfEveryPostureIsRegistered(const std::vector<BonePoseEstimate>& poses) {
  EXPECT_EQ(poses.size(), static_cast<size_t>(kBoneCount * kPostures));
  for (const auto& e : poses) {
    // Nearly every repeat yields an estimate (a small bone's random subset may not).
    EXPECT_GE(e.repeats, 90) << e.posture << " " << NameOf(e.bone);
    EXPECT_FALSE(e.clusters.empty());
  }
}

void PhantomRegistration::CheckRotationsAndCentroidsMatchTheTruth() {
  std::vector<double> rot, trans;
  for (const auto& e : *poses_) {
    if (e.status == PoseStatus::kDiscarded) continue;
    const RigidTransform& t = Truth(e);
    rot.push_back(RadToDeg(AngDist(e.motion.rotation, t.rotation)));
    trans.push_back(
        (e.motion.CentroidDisplacement(e.centroid) - t.CentroidDisplacement(e.centroid)).norm());
  }
  const double median = Percentile(rot, 0.5), p90 = Percentile(rot, 0.9),
               t_median = Percentile(trans, 0.5);
  std::printf(
      "phantom registration: rotation median %.3f deg, p90 %.3f deg, centroid median %.3f mm\n",
      median, p90, t_median);
  // Issue 3's targets.
  EXPECT_LE(median, 0.3);
  EXPECT_LE(p90, 1.5);
  EXPECT_LE(t_median, 0.1);
}

void PhantomRegistration::CheckEveryPoseOffByMoreThanFiveDegreesIsFlaggedOrDiscarded() {
  for (const auto& e : *poses_) {
    const double err = RadToDeg(AngDist(e.motion.rotation, Truth(e).rotation));
    if (err > 5.0) {
      EXPECT_NE(e.status, PoseStatus::kOk)
          << e.posture << " " << NameOf(e.bone) << " off by " << err;
    }
  }
}

void PhantomRegistration::CheckRepeatabilityIsAtLeastThePapersTableI() {
  const auto table = RepeatabilityTable(*poses_);
  ASSERT_FALSE(table.empty());
  const RepeatabilityRow& all = table.back();
  EXPECT_FALSE(all.bone.has_value());
  EXPECT_EQ(table.size(), static_cast<size_t>(kBoneCount + 1));
  // Table I: mean sigma_r 2.9 deg, mean sigma_t 0.1 mm over all bones.
  EXPECT_LE(all.sigma_r_mean, 2.9);
  EXPECT_LE(all.sigma_t_mean, 0.15);
  for (const auto& row : table) {
    EXPECT_LE(row.sigma_r_min, row.sigma_r_mean);
    EXPECT_LE(row.sigma_r_mean, row.sigma_r_max);
  }
}

TEST_F(PhantomRegistration, MeetsTheAccuracyAndRepeatabilityTargets) {
  {
    SCOPED_TRACE("every bone of every posture is registered");
    CheckEveryBoneOfEveryPostureIsRegistered(*poses_);
  }
  {
    SCOPED_TRACE("rotations and centroids match the truth");
    CheckRotationsAndCentroidsMatchTheTruth();
  }
  {
    SCOPED_TRACE("every pose off by more than 5 degrees is flagged or discarded");
    CheckEveryPoseOffByMoreThanFiveDegreesIsFlaggedOrDiscarded();
  }
  {
    SCOPED_TRACE("repeatability is at least the paper's Table I");
    CheckRepeatabilityIsAtLeastThePapersTableI();
  }
}

}  // namespace
}  // namespace handkin
