// Registration straight into unsegmented posture images (issue 18), on the phantom against its
// truth: only the reference posture's label map is read; every other posture is its grey image
// alone. One suite, one fixture: the phantom and the registration are the expensive part.
#include "core/registration/image_registration.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>

#include "core/geometry/rotation.h"
#include "core/phantom/phantom.h"
#include "core/util/statistics.h"
#include "core/util/thread_pool.h"
#include "core/volume/volume.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

constexpr int kPostures = 3;

class ImageRegistration : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    ThreadPool pool(2);
    PhantomOptions p;
    p.seed = 23;
    p.postures.count = kPostures;
    auto truth = WritePhantom(p, dir_->path().string(), pool, NoProgress());
    ASSERT_TRUE(truth.ok()) << truth.status().ToString();
    truth_ = new PhantomTruth(std::move(*truth));
    const auto path = [](const std::string& f) { return (dir_->path() / f).string(); };

    const TruthPosture& ref = truth_->postures[0];
    auto labels = ReadLabelVolume(path(ref.labels_file));
    auto image = ReadGreyVolume(path(ref.image_file));
    ASSERT_TRUE(labels.ok() && image.ok());
    ImageRegistrationOptions o;
    auto reference = PrepareImageReference(std::move(*labels), *image, o, pool);
    ASSERT_TRUE(reference.ok()) << reference.status().ToString();
    images_ = new std::vector<GreyVolume>();
    for (int i = 1; i <= kPostures; ++i)
      images_->push_back(*ReadGreyVolume(path(truth_->postures[i].image_file)));
    std::vector<ImagePosture> postures;
    for (int i = 1; i <= kPostures; ++i)
      postures.push_back({truth_->postures[i].name, &(*images_)[i - 1]});
    auto results = RegisterIntoImages(*reference, postures, o, pool);
    ASSERT_TRUE(results.ok()) << results.status().ToString();
    results_ = new std::vector<ImagePostureResult>(std::move(*results));
  }
  static void TearDownTestSuite() {
    delete results_;
    delete images_;
    delete truth_;
    delete dir_;
  }

  static testing::TempDir* dir_;
  static PhantomTruth* truth_;
  static std::vector<GreyVolume>* images_;
  static std::vector<ImagePostureResult>* results_;
};
testing::TempDir* ImageRegistration::dir_ = nullptr;
PhantomTruth* ImageRegistration::truth_ = nullptr;
std::vector<GreyVolume>* ImageRegistration::images_ = nullptr;
std::vector<ImagePostureResult>* ImageRegistration::results_ = nullptr;

std::string ClassOf(Bone b) {
  return std::string(NameOf(InfoOf(b).kind));
}

double RotationError(const BonePoseEstimate& e, const RigidTransform& truth) {
  return RadToDeg(AngDist(e.motion.rotation, truth.rotation));
}

TEST_F(ImageRegistration, EveryBoneOfEveryPostureIsAnsweredWithItsConfidence) {
  for (const ImagePostureResult& r : *results_) {
    ASSERT_EQ(r.poses.size(), static_cast<size_t>(kBoneCount));
    for (const BonePoseEstimate& e : r.poses) {
      EXPECT_NE(std::find(e.notes.begin(), e.notes.end(), "from-image"), e.notes.end());
      if (e.status == PoseStatus::kDiscarded) continue;
      EXPECT_GE(e.repeats, 90) << e.posture << " " << NameOf(e.bone);
      EXPECT_GT(e.sigma_r, 0);
      EXPECT_FALSE(e.clusters.empty());
    }
  }
}

// The targets are the benchmark's (median 0.5 deg, p90 2 deg); three postures are too
// few for a 90th percentile, so the test bounds the median per class and the worst unflagged.
TEST_F(ImageRegistration, PosesMatchTheTruthPerBoneClass) {
  std::map<std::string, std::vector<double>> errors;
  for (int i = 0; i < kPostures; ++i) {
    const TruthPosture& tp = truth_->postures[i + 1];
    for (const BonePoseEstimate& e : (*results_)[i].poses) {
      if (e.status == PoseStatus::kDiscarded) continue;
      const RigidTransform& t = tp.poses[Index(e.bone)];
      errors[ClassOf(e.bone)].push_back(RotationError(e, t));
      EXPECT_LT(
          (e.motion.CentroidDisplacement(e.centroid) - t.CentroidDisplacement(e.centroid)).norm(),
          e.status == PoseStatus::kOk ? 0.5 : 1e9)
          << tp.name << " " << NameOf(e.bone);
    }
  }
  for (const char* c : {"metacarpals", "proximal phalanges", "middle phalanges"})
    EXPECT_LT(Percentile(errors[c], 0.5), 0.5) << c;
  EXPECT_LT(Percentile(errors["distal phalanges"], 0.5), 1.0);
  for (const auto& [c, v] : errors) EXPECT_GE(v.size(), static_cast<size_t>(kPostures * 4)) << c;
}

TEST_F(ImageRegistration, EveryPoseOffByMoreThanFiveDegreesIsFlaggedOrDiscarded) {
  for (int i = 0; i < kPostures; ++i) {
    const TruthPosture& tp = truth_->postures[i + 1];
    for (const BonePoseEstimate& e : (*results_)[i].poses) {
      if (e.status != PoseStatus::kOk) continue;
      EXPECT_LT(RotationError(e, tp.poses[Index(e.bone)]), 5.0) << tp.name << " " << NameOf(e.bone);
    }
  }
}

// Dice against the reference's label map carried by the true poses measures the registration
// alone; against the posture's own (simulated manual) segmentation it cannot beat what the
// true poses give, since two segmentations of one bone differ by the segmenters' errors.
TEST_F(ImageRegistration, PropagatedLabelMapsOverlapTheTruthAsTheTruePosesDo) {
  for (int i = 0; i < kPostures; ++i) {
    const TruthPosture& tp = truth_->postures[i + 1];
    const ImagePostureResult& r = (*results_)[i];
    EXPECT_EQ(r.propagated.grid.dims, (*images_)[i].grid.dims);
    const LabelVolume segmented = *ReadLabelVolume((dir_->path() / tp.labels_file).string());
    BoneMotions truth_motions;
    for (const auto& b : AllBones()) truth_motions[Index(b.bone)] = tp.poses[Index(b.bone)];
    const LabelVolume reference =
        *ReadLabelVolume((dir_->path() / truth_->postures[0].labels_file).string());
    const LabelVolume carried = PropagateLabels(reference, truth_motions, segmented.grid, Serial());
    const auto by_truth = DiceByBone(r.propagated, carried);
    const auto vs_labels = DiceByBone(r.propagated, segmented);
    const auto ceiling = DiceByBone(carried, segmented);
    for (const BonePoseEstimate& e : r.poses) {
      if (e.status != PoseStatus::kOk) continue;
      const int k = Index(e.bone);
      const bool distal = InfoOf(e.bone).kind == BoneKind::kDistalPhalanx;
      EXPECT_GE(by_truth[k].value_or(0), distal ? 0.85 : 0.90) << tp.name << " " << NameOf(e.bone);
      EXPECT_GE(vs_labels[k].value_or(0), ceiling[k].value_or(1) - 0.03)
          << tp.name << " " << NameOf(e.bone);
    }
  }
}

}  // namespace
}  // namespace handkin
