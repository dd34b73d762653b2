// Model JSON read back for forward kinematics, and pose review.
#include <gtest/gtest.h>

#include "core/fitting/hand_fit.h"
#include "core/geometry/rotation.h"
#include "core/io/json_geometry.h"
#include "core/io/model_json.h"
#include "core/io/pose_json.h"
#include "core/io/pose_set_json.h"
#include "core/phantom/phantom.h"
#include "core/phantom/truth_poses.h"
#include "core/util/thread_pool.h"

namespace handkin {
namespace {

TEST(ModelJson, ForwardKinematicsFromTheJsonReproducesThePoses) {
  ThreadPool pool;
  Progress& progress = NoProgress();
  PhantomOptions options;
  options.postures.count = 12;
  options.model.sdf_spacing_mm = 1.0;
  const PhantomTruth truth = SimulateTruth(options, pool).value();
  const PoseSet poses = TruthPoses(truth);
  HandFitOptions o;
  o.limits = {3.0, 1.5};
  o.joint.loocv = false;
  const HandFit fit = FitHand(poses, o, pool, progress).value();
  // Through JSON text, as a client would have it.
  const nlohmann::json model =
      nlohmann::json::parse(ModelJson(fit, poses, {"m1", "h1", nullptr}).dump());
  const ModelKinematics k = ModelKinematicsFromJson(model).value();

  for (size_t p = 1; p < truth.postures.size(); ++p) {
    const TruthPosture& posture = truth.postures[p];
    nlohmann::json request = {{"coordinates", nlohmann::json::object()}};
    for (const auto& joint : model["joints"]) {
      const auto& angles = joint["angles_deg"][posture.name];
      for (size_t c = 0; c < joint["coordinates"].size(); ++c)
        request["coordinates"][joint["coordinates"][c]["name"].get<std::string>()] = angles[c];
    }
    const nlohmann::json out = ModelPoseJson(k, request).value();
    ASSERT_EQ(out["poses"].size(), static_cast<size_t>(kBoneCount));
    // The model holds MC2 still; the truth moves the whole hand a little.
    const RigidTransform to_mc2 = posture.poses[Index(Bone::kMC2)].Inverse();
    for (const auto& pose : out["poses"]) {
      const Bone b = *BoneFromName(pose["bone"].get<std::string>());
      const RigidTransform got = MotionFromBonePoseJson(pose).value();
      const RigidTransform want = to_mc2 * posture.poses[Index(b)];
      const Eigen::Vector3d& c = truth.centroids[Index(b)];
      EXPECT_LT(RadToDeg(AngDist(got.rotation, want.rotation)), 1e-3) << NameOf(b);
      EXPECT_LT((got * c - want * c).norm(), 1e-3) << NameOf(b);
    }
  }
  EXPECT_FALSE(ModelPoseJson(k, {{"coordinates", {{"XYZ_flexion", 10}}}}).ok());
  EXPECT_FALSE(ModelKinematicsFromJson(nlohmann::json::array()).ok());
}

nlohmann::json FlaggedPose() {
  const RigidTransform chosen = RotationAboutLine(Eigen::Vector3d::UnitY(), {0, 0, 0}, 0.1);
  nlohmann::json pose = BonePoseJson("p01", Bone::kPD5, chosen, {1, 2, 3});
  const Eigen::Vector4d other = QuaternionFromMatrix(MatrixFromRotationVector({0, 0, M_PI}));
  pose["clusters"] = {{{"size", 40}, {"quaternion", {1, 0, 0, 0}}, {"translation_mm", {0, 0, 0}}},
                      {{"size", 38},
                       {"quaternion", {other[0], other[1], other[2], other[3]}},
                       {"translation_mm", {0.5, 0, 0}},
                       {"sigma_r_deg", 1.5},
                       {"sigma_t_mm", 0.1}}};
  pose["chosen_cluster"] = 0;
  pose["status"] = "flagged";
  pose["flags"] = {"ambiguous"};
  return pose;
}

TEST(PoseReview, ChoosingAnotherClusterMakesItsMeanThePose) {
  const nlohmann::json reviewed = ReviewPose(FlaggedPose(), {{"cluster", 1}}).value();
  EXPECT_EQ(reviewed["status"], "reviewed");
  EXPECT_EQ(reviewed["chosen_cluster"], 1);
  const RigidTransform m = MotionFromBonePoseJson(reviewed).value();
  EXPECT_NEAR(RadToDeg(RotationAngle(m.rotation)), 180, 1e-6);
  EXPECT_LT((m.CentroidDisplacement({1, 2, 3}) - Eigen::Vector3d(0.5, 0, 0)).norm(), 1e-9);
  EXPECT_EQ(reviewed["sigma_r_deg"], 1.5);
  EXPECT_EQ(reviewed["review_priority"], 0) << "a person has decided";
  // Reviewed again: still one "reviewed" flag.
  const nlohmann::json twice = ReviewPose(reviewed, {{"cluster", 0}}).value();
  int count = 0;
  for (const auto& f : twice["flags"]) count += f == "reviewed";
  EXPECT_EQ(count, 1) << twice["flags"].dump();
}

TEST(PoseReview, APoseRegistrationFoundNoMotionForCannotBeTakenBack) {
  nlohmann::json none = FlaggedPose();
  none["status"] = "discarded";
  none["flags"] = {"no-estimate"};
  const auto back = ReviewPose(none, {{"discard", false}});
  ASSERT_FALSE(back.ok());
  EXPECT_EQ(back.status().reason(), "review-invalid");
  EXPECT_EQ(ReviewPose(none, {{"cluster", 1}}).value()["status"], "reviewed")
      << "choosing a cluster still works";
  // A pose a person discarded is taken back.
  const nlohmann::json discarded = ReviewPose(FlaggedPose(), {{"discard", true}}).value();
  EXPECT_EQ(ReviewPose(discarded, {{"discard", false}}).value()["status"], "reviewed");
}

TEST(PoseReview, DiscardingAndBadReviews) {
  const nlohmann::json discarded = ReviewPose(FlaggedPose(), {{"discard", true}}).value();
  EXPECT_EQ(discarded["status"], "discarded");
  EXPECT_EQ(discarded["rotation"], FlaggedPose()["rotation"]);  // the numbers stay as they were
  PoseSet set;
  ASSERT_TRUE(AddPoseSetJson({{"poses", {discarded}}}, &set).ok());
  EXPECT_TRUE(set.Find("p01", Bone::kPD5)->discarded);
  for (const nlohmann::json& bad : {nlohmann::json{{"cluster", 2}}, nlohmann::json{{"cluster", -1}},
                                    nlohmann::json{{"discard", "yes"}}, nlohmann::json::object(),
                                    nlohmann::json{{"cluster", 1}, {"discard", true}}}) {
    const auto r = ReviewPose(FlaggedPose(), bad);
    ASSERT_FALSE(r.ok()) << bad.dump();
    EXPECT_EQ(r.status().reason(), "review-invalid");
  }
}

}  // namespace
}  // namespace handkin
