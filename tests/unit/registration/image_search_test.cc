// The NCC search alone (image_search.h): which pyramid level each bone is looked for on, and
// that a finger whose metacarpal chain is not segmented is still found from its first bone.
#include "core/registration/image_search.h"

#include <gtest/gtest.h>

#include "core/geometry/rotation.h"
#include "core/phantom/phantom.h"
#include "core/registration/image_registration.h"
#include "core/util/thread_pool.h"
#include "core/volume/resampling.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

// One posture besides the reference, of the middle finger alone: MC3 has no parent in the
// label map, so it is looked for as the root is.
class OneFinger : public ::testing::Test {
 protected:
  // Built once for the suite (one process: handkin_test_suite).
  struct Shared {
    testing::TempDir dir;
    PhantomTruth truth;
    LabelVolume labels;  // the reference posture's
    std::vector<GreyVolume> images;
    ImageSearchOptions options;
    std::vector<BoneTemplate> templates;
    bool ready = false;
  };
  static void SetUpTestSuite() {
    shared_ = new Shared();
    ThreadPool pool(2);
    PhantomOptions p;
    p.seed = 4;
    p.postures.count = 1;
    p.bones = {Bone::kMC3, Bone::kPP3, Bone::kPM3, Bone::kPD3};
    auto written = WritePhantom(p, shared_->dir.path().string(), pool, NoProgress());
    ASSERT_TRUE(written.ok()) << written.status().ToString();
    shared_->truth = std::move(*written);
    LabelReadOptions subset;
    subset.require_all_bones = false;
    auto labels = ReadLabelVolume(Path(shared_->truth.postures[0].labels_file), subset);
    ASSERT_TRUE(labels.ok()) << labels.status().ToString();
    shared_->labels = std::move(*labels);
    for (const TruthPosture& tp : shared_->truth.postures) {
      auto image = ReadGreyVolume(Path(tp.image_file));
      ASSERT_TRUE(image.ok()) << image.status().ToString();
      shared_->images.push_back(std::move(*image));
    }
    auto made = MakeBoneTemplates(shared_->labels, shared_->images[0], shared_->options, pool);
    ASSERT_TRUE(made.ok()) << made.status().ToString();
    shared_->templates = std::move(*made);
    shared_->ready = true;
  }
  static void TearDownTestSuite() { delete shared_; }
  void SetUp() override { ASSERT_TRUE(shared_->ready) << "the phantom could not be made"; }
  static std::string Path(const std::string& f) { return (shared_->dir.path() / f).string(); }

  static Shared* shared_;
  const PhantomTruth& truth_ = shared_->truth;
  const LabelVolume& labels_ = shared_->labels;
  const std::vector<GreyVolume>& images_ = shared_->images;
  const ImageSearchOptions& options_ = shared_->options;
  const std::vector<BoneTemplate>& templates_ = shared_->templates;
};
OneFinger::Shared* OneFinger::shared_ = nullptr;

TEST_F(OneFinger, ABoneWithoutASegmentedParentIsLookedForOnTheRootsLevel) {
  ASSERT_EQ(templates_.size(), 4u);
  for (const BoneTemplate& t : templates_)
    EXPECT_EQ(t.root_level, t.bone == Bone::kMC3) << NameOf(t.bone);
}

// The joints' level is finer than the root's: its samples lie closer to the bone.
TEST_F(OneFinger, APhalanxsCoarseTemplateReachesLessFarThanTheRootsWould) {
  ASSERT_LT(options_.joint_coarse_voxel_mm, options_.coarse_voxel_mm);
  ASSERT_LT(options_.joint_coarse_neighbourhood_mm, options_.coarse_neighbourhood_mm);
  ImageSearchOptions wide = options_;
  wide.joint_coarse_neighbourhood_mm = options_.coarse_neighbourhood_mm;
  ThreadPool pool(2);
  const auto widened = MakeBoneTemplates(labels_, images_[0], wide, pool);
  ASSERT_TRUE(widened.ok());
  for (size_t i = 0; i < templates_.size(); ++i) {
    const auto farthest = [](const BoneTemplate& t) {
      double d = 0;
      for (const Eigen::Vector3d& x : t.coarse.positions) d = std::max(d, (x - t.centroid).norm());
      return d;
    };
    if (templates_[i].root_level)
      EXPECT_NEAR(farthest(templates_[i]), farthest((*widened)[i]), 1e-9);
    else
      EXPECT_LT(farthest(templates_[i]), farthest((*widened)[i]) - 0.5)
          << NameOf(templates_[i].bone);
  }
}

// The coarse samples are the level's grey values: the template matches the reference image's
// own level where it stands, and no other level as well.
TEST_F(OneFinger, ATemplatesCoarseSamplesComeFromItsOwnLevel) {
  for (const BoneTemplate& t : templates_) {
    const double own = t.root_level ? options_.coarse_voxel_mm : options_.joint_coarse_voxel_mm;
    const double other = t.root_level ? options_.joint_coarse_voxel_mm : options_.coarse_voxel_mm;
    const int n = static_cast<int>(t.coarse.positions.size());
    const RigidTransform still = RigidTransform::Identity();
    const double on_own = TemplateNcc(t.coarse, still, Coarsened(images_[0], own), n);
    EXPECT_GT(on_own, 0.98) << NameOf(t.bone);
    EXPECT_LT(TemplateNcc(t.coarse, still, Coarsened(images_[0], other), n), on_own - 0.01)
        << NameOf(t.bone);
  }
}

TEST_F(OneFinger, EveryBoneIsFoundNearItsTruePose) {
  const ImageSearchResult r = SearchBonesInImage(templates_, images_[1], options_);
  for (const BoneTemplate& t : templates_) {
    const auto& m = r.motions[Index(t.bone)];
    ASSERT_TRUE(m.has_value()) << NameOf(t.bone);
    const RigidTransform& truth = truth_.postures[1].poses[Index(t.bone)];
    EXPECT_LT(RadToDeg(AngDist(m->rotation, truth.rotation)), 5.0) << NameOf(t.bone);
    EXPECT_LT((*m * t.centroid - truth * t.centroid).norm(), 1.0) << NameOf(t.bone);
    EXPECT_GT(r.ncc[Index(t.bone)], 0.5) << NameOf(t.bone);
  }
}

// A job stopped by a person after `allowed` questions "cancelled?" were answered no.
class Stopped : public Progress {
 public:
  explicit Stopped(int allowed) : allowed_(allowed) {}
  void Update(int64_t, int64_t, std::string_view) override { ++updates; }
  bool IsCancelled() const override { return ++asked_ > allowed_; }
  int updates = 0;

 private:
  int allowed_;
  mutable int asked_ = 0;
};

TEST_F(OneFinger, ACancelledSearchStopsBeforeTheNextBone) {
  Stopped after_one(1);  // MC3 (no parent: looked for as the root is) is searched, then stop
  const ImageSearchResult r =
      SearchBonesInImage(templates_, images_[1], options_, nullptr, &after_one);
  EXPECT_TRUE(r.cancelled);
  EXPECT_TRUE(r.motions[Index(Bone::kMC3)].has_value());
  for (Bone b : {Bone::kPP3, Bone::kPM3, Bone::kPD3})
    EXPECT_FALSE(r.motions[Index(b)].has_value()) << NameOf(b);
  EXPECT_FALSE(SearchBonesInImage(templates_, images_[1], options_).cancelled);
}

TEST_F(OneFinger, ACancelledRegistrationIntoImagesSaysSo) {
  ThreadPool pool(2);
  const ImageRegistrationOptions o;
  auto reference = PrepareImageReference(labels_, images_[0], o, pool);
  ASSERT_TRUE(reference.ok()) << reference.status().ToString();
  Stopped stopped(0);
  const auto r = RegisterIntoImages(*reference, {{"p01", &images_[1]}}, o, pool, stopped);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled) << r.status().ToString();
  EXPECT_EQ(stopped.updates, 0) << "no posture was searched";
}

}  // namespace
}  // namespace handkin
