// The NCC search alone (image_search.h): which pyramid level each bone is looked for on, and
// that a finger whose metacarpal chain is not segmented is still found from its first bone.
#include "core/registration/image_search.h"

#include <gtest/gtest.h>

#include "core/geometry/rotation.h"
#include "core/phantom/phantom.h"
#include "core/registration/image_registration.h"
#include "core/registration/label_propagation.h"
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

// Step 3's choice (ChooseByImage): a pose the points got wrong gives way to the search's when the
// image shows the bone there, and a pose the image agrees with is left alone.
class ImageChoice : public OneFinger {
 protected:
  // Prepared once for the suite: the reference, the posture's points (from the reference carried
  // by the true poses), their registration and the image search.
  struct Prepared {
    ImageReference reference;
    std::vector<BonePoints> points;
    std::vector<BonePoseEstimate> poses;
    BoneMotions search;
    bool ready = false;
  };
  static void SetUpTestSuite() {
    OneFinger::SetUpTestSuite();
    prepared_ = new Prepared();
    if (!shared_->ready) return;
    const ImageRegistrationOptions o;
    ThreadPool pool(2);
    auto reference = PrepareImageReference(shared_->labels, shared_->images[0], o, pool);
    ASSERT_TRUE(reference.ok()) << reference.status().ToString();
    prepared_->reference = std::move(*reference);
    BoneMotions true_motions;
    for (const ReferenceBone& b : prepared_->reference.bones)
      true_motions[Index(b.points.bone)] = shared_->truth.postures[1].poses[Index(b.points.bone)];
    const GreyVolume& image = shared_->images[1];
    const LabelVolume carried = PropagateLabels(shared_->labels, true_motions, image.grid, pool);
    auto points = ExtractBonePoints(carried, &image, {}, o.points, pool);
    ASSERT_TRUE(points.ok()) << points.status().ToString();
    prepared_->points = std::move(*points);
    prepared_->poses =
        RegisterPosture(prepared_->reference.bones, prepared_->points, "p01", o.registration, pool);
    prepared_->search = SearchBonesInImage(prepared_->reference.templates, image, o.search).motions;
    prepared_->ready = true;
  }
  static void TearDownTestSuite() {
    delete prepared_;
    OneFinger::TearDownTestSuite();
  }
  void SetUp() override {
    OneFinger::SetUp();
    ASSERT_TRUE(prepared_->ready) << "the posture could not be prepared";
    ASSERT_EQ(poses_.size(), 4u);
  }
  // PD3's pose from the poses, and its error against the truth.
  BonePoseEstimate& Pd3(ImagePostureResult& r) {
    for (BonePoseEstimate& e : r.poses) {
      if (e.bone == Bone::kPD3) return e;
    }
    ADD_FAILURE() << "no PD3";
    return r.poses.front();
  }
  double ErrorDeg(const BonePoseEstimate& e) const {
    return RadToDeg(AngDist(e.motion.rotation, truth_.postures[1].poses[Index(e.bone)].rotation));
  }
  // PD3 turned 108 deg about its long axis, through its centroid.
  RigidTransform Turned(const RigidTransform& m) const {
    for (const ReferenceBone& b : reference_.bones) {
      if (b.points.bone != Bone::kPD3) continue;
      const Eigen::Matrix3d turn = Eigen::AngleAxisd(M_PI * 0.6, b.long_axis).toRotationMatrix();
      return m * RigidTransform::FromCentroidDisplacement(turn, Eigen::Vector3d::Zero(),
                                                          b.points.centroid);
    }
    return m;
  }

  static Prepared* prepared_;
  const ImageRegistrationOptions o_;
  const ImageReference& reference_ = prepared_->reference;
  const std::vector<BonePoints>& points_ = prepared_->points;
  const std::vector<BonePoseEstimate>& poses_ = prepared_->poses;
  const BoneMotions& search_ = prepared_->search;
};
ImageChoice::Prepared* ImageChoice::prepared_ = nullptr;

TEST_F(ImageChoice, AFallbackTheImageDoesNotShowGivesWayToTheSearchsMotion) {
  ImagePostureResult r;
  r.poses = poses_;
  BonePoseEstimate& pd3 = Pd3(r);
  ASSERT_LT(ErrorDeg(pd3), 3.0) << "the points alone find PD3 on this phantom";
  pd3.motion = Turned(pd3.motion);
  pd3.flags = {"fallback"};
  pd3.status = PoseStatus::kFlagged;
  ASSERT_GT(ErrorDeg(pd3), 60.0);
  (void)ChooseByImage(reference_, images_[1], points_, {&search_}, o_, r);
  EXPECT_LT(ErrorDeg(Pd3(r)), 3.0);
  EXPECT_EQ(Pd3(r).path, "image-search");
  EXPECT_EQ(Pd3(r).flags, std::vector<std::string>{"chosen-by-image"})
      << "the fallback described the points' pose, not this one";
  EXPECT_EQ(Pd3(r).review_priority, 1);
  EXPECT_EQ(Pd3(r).status, PoseStatus::kFlagged);
  EXPECT_NEAR(Pd3(r).sigma_r, DegToRad(5.0), 1e-12);
  EXPECT_TRUE(Pd3(r).refinement.has_value()) << "ICP ran from the search's motion";
  EXPECT_TRUE(Pd3(r).clustered_motion.rotation.isApprox(search_[Index(Bone::kPD3)]->rotation));
  EXPECT_GT(r.ncc[Index(Bone::kPD3)], 0.5);
  for (size_t i = 0; i < r.poses.size(); ++i) {
    if (r.poses[i].bone == Bone::kPD3) continue;
    EXPECT_TRUE(r.poses[i].motion.rotation.isApprox(poses_[i].motion.rotation))
        << NameOf(r.poses[i].bone) << ": the image shows it where the points put it";
    EXPECT_NE(r.poses[i].path, "image-search");
  }
}

// Not a fallback: the points agreed on the turned pose, but the image does not show PD3 there.
TEST_F(ImageChoice, APoseBelowThePosturesNccLimitGivesWayToo) {
  ImagePostureResult r;
  r.poses = poses_;
  Pd3(r).motion = Turned(Pd3(r).motion);
  Pd3(r).flags.clear();
  Pd3(r).status = PoseStatus::kOk;
  const double limit = ChooseByImage(reference_, images_[1], points_, {}, o_, r);
  ASSERT_LT(r.ncc[Index(Bone::kPD3)], limit) << "the image must doubt the turned pose";
  const double limit_after = ChooseByImage(reference_, images_[1], points_, {&search_}, o_, r);
  EXPECT_LT(ErrorDeg(Pd3(r)), 3.0);
  EXPECT_EQ(Pd3(r).path, "image-search");
  EXPECT_GE(r.ncc[Index(Bone::kPD3)], limit_after);
}

TEST_F(ImageChoice, APoseTheImageShowsIsKeptWhateverTheSearchSays) {
  ImagePostureResult r;
  r.poses = poses_;
  BoneMotions wrong = search_;
  wrong[Index(Bone::kPD3)] = Turned(*search_[Index(Bone::kPD3)]);
  const RigidTransform before = Pd3(r).motion;
  Pd3(r).flags = {"fallback"};  // doubted by the points, shown by the image
  (void)ChooseByImage(reference_, images_[1], points_, {&wrong}, o_, r);
  EXPECT_TRUE(Pd3(r).motion.rotation.isApprox(before.rotation)) << ErrorDeg(Pd3(r));
  EXPECT_NE(Pd3(r).path, "image-search");
}

}  // namespace
}  // namespace handkin
