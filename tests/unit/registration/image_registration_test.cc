// Registration straight into unsegmented posture images (issue 18), on the phantom against its
// truth: only the reference posture's label map is read; every other posture is its grey image
// alone. One suite, one fixture: the phantom and the registration are the expensive part.
#include "core/registration/image_registration.h"

#include <gtest/gtest.h>

#include <algorithm>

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

TEST_F(ImageRegistration, Explore) {
  for (int i = 0; i < kPostures; ++i) {
    const TruthPosture& tp = truth_->postures[i + 1];
    const ImagePostureResult& r = (*results_)[i];
    const LabelVolume truth_labels = *ReadLabelVolume((dir_->path() / tp.labels_file).string());
    const auto dice = DiceByBone(r.propagated, truth_labels);
    for (const BonePoseEstimate& e : r.poses) {
      const RigidTransform& t = tp.poses[Index(e.bone)];
      const auto& s = r.search.motions[Index(e.bone)];
      const auto pj = ParentJointOf(e.bone);
      const double rel =
          pj ? RadToDeg(AngDist(t.rotation, tp.poses[Index(InfoOf(*pj).parent)].rotation)) : 0;
      printf("rel %6.1f ", rel);
      printf(
          "%s %-4s search %6.2f deg %5.2f mm ncc %.3f | reg %6.2f deg %5.2f mm %s %s dice %.3f\n",
          tp.name.c_str(), std::string(NameOf(e.bone)).c_str(),
          s ? RadToDeg(AngDist(s->rotation, t.rotation)) : -1.0,
          s ? (s->CentroidDisplacement(e.centroid) - t.CentroidDisplacement(e.centroid)).norm()
            : -1.0,
          r.search.ncc[Index(e.bone)], RadToDeg(AngDist(e.motion.rotation, t.rotation)),
          (e.motion.CentroidDisplacement(e.centroid) - t.CentroidDisplacement(e.centroid)).norm(),
          std::string(NameOf(e.status)).c_str(), e.path.c_str(), dice[Index(e.bone)].value_or(-1));
    }
  }
}

}  // namespace
}  // namespace handkin
