// The model and pose documents read back into their records (and written again the same),
// forward kinematics from a model read back, and pose review through the pose codec as the
// service runs it.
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

// Two documents alike but for rounding in the last digits of their numbers.
::testing::AssertionResult JsonNear(const nlohmann::json& a, const nlohmann::json& b,
                                    const std::string& at = "") {
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    if (std::abs(x - y) <= 1e-9 * std::max(1.0, std::abs(x))) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << at << ": " << x << " vs " << y;
  }
  if (a.type() != b.type() || a.size() != b.size())
    return ::testing::AssertionFailure() << at << ": " << a.dump() << " vs " << b.dump();
  if (a.is_object()) {
    for (const auto& [key, value] : a.items()) {
      if (!b.contains(key)) return ::testing::AssertionFailure() << at << "/" << key << " missing";
      if (auto r = JsonNear(value, b[key], at + "/" + key); !r) return r;
    }
    return ::testing::AssertionSuccess();
  }
  if (a.is_array()) {
    for (size_t i = 0; i < a.size(); ++i)
      if (auto r = JsonNear(a[i], b[i], at + "/" + std::to_string(i)); !r) return r;
    return ::testing::AssertionSuccess();
  }
  if (a == b) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << at << ": " << a.dump() << " vs " << b.dump();
}

// A fit of the phantom's true poses, with chains, as the service stores it.
struct FittedModel {
  PhantomTruth truth;
  PoseSet poses;
  nlohmann::json document;
};

const FittedModel& Fitted() {
  static const FittedModel f = [] {
    ThreadPool pool;
    PhantomOptions options;
    options.postures.count = 12;
    options.model.sdf_spacing_mm = 1.0;
    FittedModel out;
    out.truth = SimulateTruth(options, pool).value();
    out.poses = TruthPoses(out.truth);
    HandFitOptions o;
    o.limits = {3.0, 1.5};
    o.joint.loocv = false;
    const HandFit fit = FitHand(out.poses, o, pool, NoProgress()).value();
    const std::vector<FingerChainFit> chains = FitFingerChains(fit, out.poses, {}, pool);
    // Through JSON text, as a client would have it.
    out.document = nlohmann::json::parse(ModelJson(ModelOf(fit, out.poses,
                                                           {.id = "m1",
                                                            .hand = "h1",
                                                            .chains = &chains,
                                                            .reference_posture = "p00",
                                                            .source = "mri"}))
                                             .dump());
    return out;
  }();
  return f;
}

TEST(ModelJson, ADocumentReadBackIsWrittenAgainAsItWas) {
  const nlohmann::json& doc = Fitted().document;
  const Model m = ModelFromJson(doc).value();
  EXPECT_EQ(m.id, "m1");
  EXPECT_EQ(m.source, "mri");
  EXPECT_EQ(m.reference_posture, "p00");
  ASSERT_TRUE(m.chains.has_value());
  EXPECT_EQ(m.chains->size(), 5u);
  EXPECT_TRUE(JsonNear(doc, ModelJson(m)));
  EXPECT_TRUE(JsonNear(ModelJson(m), doc));
  // Every fitted axis says how well it is known, and reads back so.
  for (const ModelJoint& j : m.joints) {
    if (!j.fitted) continue;
    ASSERT_EQ(j.uncertainty.size(), j.axes.axes.size()) << NameOf(j.joint);
    EXPECT_EQ(j.uncertainty[0].resamples, 200);
    EXPECT_EQ(j.uncertainty[0].method, "bootstrap");
  }
}

TEST(ModelJson, PosturesLeftOutOfAFitReadBack) {
  nlohmann::json doc = Fitted().document;
  doc["joints"][8]["left_out"] = {{{"posture", "p07"},
                                   {"rot_deg", 24.5},
                                   {"trans_mm", 1.25},
                                   {"reason", "rotation 24.5 deg > 4 x median 1.10 deg"}}};
  doc["joints"][8]["candidates"][0]["left_out"] = 1;
  const Model m = ModelFromJson(doc).value();
  const ModelJoint& j = m.joint(*JointFromName(doc["joints"][8]["name"].get<std::string>()));
  ASSERT_EQ(j.left_out.size(), 1u);
  EXPECT_EQ(j.left_out[0].posture, "p07");
  EXPECT_EQ(j.left_out[0].rot_deg, 24.5);
  EXPECT_EQ(j.candidates[0].left_out, 1);
  EXPECT_TRUE(JsonNear(doc, ModelJson(m)));
  EXPECT_EQ(KinematicsOf(m).left_out[Index(j.joint)].size(), 1u);
}

// Every member of another shape is a clear "model-invalid", never an exception or a crash.
TEST(ModelJson, ADocumentOfAnotherShapeIsRefusedByName) {
  const nlohmann::json& doc = Fitted().document;
  using Mutation = void (*)(nlohmann::json&);
  const std::vector<std::pair<const char*, Mutation>> bad = {
      {"not an object", [](nlohmann::json& d) { d = nlohmann::json::array(); }},
      {"no joints", [](nlohmann::json& d) { d.erase("joints"); }},
      {"joints not a list", [](nlohmann::json& d) { d["joints"] = 7; }},
      {"a joint not an object", [](nlohmann::json& d) { d["joints"][0] = "CMC1"; }},
      {"an unknown joint", [](nlohmann::json& d) { d["joints"][0]["name"] = "XYZ9"; }},
      {"a joint twice", [](nlohmann::json& d) { d["joints"][1]["name"] = "CMC1"; }},
      {"fitted not a bool", [](nlohmann::json& d) { d["joints"][6]["fitted"] = "yes"; }},
      {"an unknown type", [](nlohmann::json& d) { d["joints"][6]["type"] = "4xyz"; }},
      {"an axis too many",
       [](nlohmann::json& d) { d["joints"][8]["axes"].push_back(d["joints"][8]["axes"][0]); }},
      {"an axis of zero length",
       [](nlohmann::json& d) {
         d["joints"][8]["axes"][0]["direction"] = {0, 0, 0};
       }},
      {"an axis point of text",
       [](nlohmann::json& d) { d["joints"][8]["axes"][0]["point_mm"] = "here"; }},
      {"left_out not a list", [](nlohmann::json& d) { d["joints"][8]["left_out"] = "p07"; }},
      {"a left-out posture without its name",
       [](nlohmann::json& d) {
         d["joints"][8]["left_out"] = {{{"rot_deg", 3}}};
       }},
      {"a left-out posture's residual of text",
       [](nlohmann::json& d) {
         d["joints"][8]["left_out"] = {{{"posture", "p1"}, {"rot_deg", "big"}}};
       }},
      {"a candidate's negative left_out",
       [](nlohmann::json& d) { d["joints"][8]["candidates"][0]["left_out"] = -1; }},
      {"an uncertainty of text",
       [](nlohmann::json& d) { d["joints"][8]["axes"][0]["uncertainty"] = "fine"; }},
      {"an uncertainty of negative resamples",
       [](nlohmann::json& d) { d["joints"][8]["axes"][0]["uncertainty"]["resamples"] = -1; }},
      {"an uncertainty cone of text",
       [](nlohmann::json& d) {
         d["joints"][8]["axes"][0]["uncertainty"]["direction_deg_95"] = "1 deg";
       }},
      {"a coordinate missing", [](nlohmann::json& d) { d["joints"][8]["coordinates"] = {}; }},
      {"a range backwards",
       [](nlohmann::json& d) {
         d["joints"][8]["coordinates"][0]["range_deg"] = {10, -10};
       }},
      {"angles of text",
       [](nlohmann::json& d) {
         d["joints"][8]["angles_deg"] = {{"p01", {"a"}}};
       }},
      {"a posture error without numbers",
       [](nlohmann::json& d) {
         d["joints"][8]["posture_errors"] = {{"p01", {{"rot_deg", "x"}}}};
       }},
      {"a candidate of an unknown type",
       [](nlohmann::json& d) { d["joints"][8]["candidates"][0]["type"] = "9z"; }},
      {"a discrepancy of text",
       [](nlohmann::json& d) { d["joints"][8]["discrepancy"]["rot_mean_deg"] = "small"; }},
      {"limits not an object", [](nlohmann::json& d) { d["limits"] = 3; }},
      {"dof not an integer", [](nlohmann::json& d) { d["dof"] = 2.5; }},
      {"a frame of two numbers",
       [](nlohmann::json& d) {
         d["frame"]["distal"] = {0, 1};
       }},
      {"a bone without centroid", [](nlohmann::json& d) { d["bones"][0].erase("centroid_mm"); }},
      {"chains not a list",
       [](nlohmann::json& d) {
         d["chains"] = {{"finger", 2}};
       }},
      {"a residual of an unknown bone",
       [](nlohmann::json& d) { d["chains"][0]["postures"][0]["residuals"][0]["bone"] = "XX"; }},
      {"an id of a number", [](nlohmann::json& d) { d["id"] = 5; }},
  };
  for (const auto& [what, mutate] : bad) {
    nlohmann::json d = doc;
    mutate(d);
    const StatusOr<Model> m = ModelFromJson(d);
    ASSERT_FALSE(m.ok()) << what;
    EXPECT_EQ(m.status().reason(), "model-invalid") << what;
  }
  // What a fit does not always have may be absent.
  nlohmann::json minimal = doc;
  for (const char* key : {"limits", "frame", "chains", "postures", "id", "hand", "dof"})
    minimal.erase(key);
  for (auto& j : minimal["joints"]) {
    j.erase("candidates");
    j.erase("posture_errors");
    j.erase("discrepancy");
  }
  EXPECT_TRUE(ModelFromJson(minimal).ok()) << ModelFromJson(minimal).status().message();
}

TEST(ModelJson, ForwardKinematicsFromTheJsonReproducesThePoses) {
  const PhantomTruth& truth = Fitted().truth;
  const nlohmann::json& model = Fitted().document;
  const ModelKinematics k = KinematicsOf(ModelFromJson(model).value());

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
}

// A review as the service runs it: the body decoded, the stored document reviewed.
StatusOr<nlohmann::json> ReviewPose(const nlohmann::json& document, const nlohmann::json& body) {
  HANDKIN_ASSIGN_OR_RETURN(const PoseReview review, PoseReviewFromJson(body));
  return ReviewPoseDocument(document, review);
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
  EXPECT_EQ(reviewed["sigma_r_deg"], 1.5);  // as the cluster has it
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
  // Only what the review decides changes: every other member is as registration wrote it.
  nlohmann::json unchanged = discarded;
  const nlohmann::json before = FlaggedPose();
  for (const char* key : {"status", "flags", "review_priority"}) {
    if (before.contains(key)) {
      unchanged[key] = before[key];
    } else {
      unchanged.erase(key);
    }
  }
  EXPECT_EQ(unchanged, before);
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

TEST(PoseJson, ARegistrationPoseReadBackIsWrittenAgainAsItWas) {
  BonePoseEstimate e;
  e.posture = "p07";
  e.bone = Bone::kPP3;
  e.motion = RotationAboutLine(Eigen::Vector3d(0.2, 1, 0).normalized(), {3, 4, 5}, 0.4);
  e.centroid = {10, 20, 30};
  e.sigma_r = DegToRad(0.8);
  e.sigma_t = 0.12;
  e.repeats = 30;
  e.clusters.push_back({27, e.motion.rotation, e.motion.CentroidDisplacement(e.centroid), e.sigma_r,
                        e.sigma_t, DegToRad(0.5)});
  e.chosen_cluster = 0;
  e.status = PoseStatus::kFlagged;
  e.flags = {"poor-fit"};
  e.notes = {"refined"};
  e.review_priority = 2;
  e.path = "clusters-chosen-by-anatomy";
  e.clustered_motion = e.motion;
  e.refinement = IcpResult{e.motion, 12, true, 0.31, 0.52, 900};
  e.refined = true;
  const nlohmann::json doc = nlohmann::json::parse(PoseEstimateJson(e).dump());
  const PoseRecord back = PoseRecordFromJson(doc).value();
  EXPECT_EQ(back.status, PoseStatus::kFlagged);
  EXPECT_EQ(back.path, e.path);
  ASSERT_TRUE(back.refinement.has_value());
  EXPECT_EQ(back.refinement->pairs, 900);
  EXPECT_TRUE(JsonNear(doc, PoseRecordJson(back)));
}

TEST(PoseJson, ADocumentOfAnotherShapeIsRefusedByName) {
  BonePoseEstimate e;
  e.posture = "p01";
  e.clusters.push_back({});
  const nlohmann::json doc = PoseEstimateJson(e);
  using Mutation = void (*)(nlohmann::json&);
  const std::vector<std::pair<const char*, Mutation>> bad = {
      {"not an object", [](nlohmann::json& d) { d = 3; }},
      {"no bone", [](nlohmann::json& d) { d.erase("bone"); }},
      {"an unknown bone", [](nlohmann::json& d) { d["bone"] = "XX"; }},
      {"no rotation", [](nlohmann::json& d) { d.erase("rotation"); }},
      {"a rotation that is none", [](nlohmann::json& d) { d["rotation"][0][0] = 5; }},
      {"a negative sigma", [](nlohmann::json& d) { d["sigma_r_deg"] = -1; }},
      {"an unknown status", [](nlohmann::json& d) { d["status"] = "fine"; }},
      {"flags not strings",
       [](nlohmann::json& d) {
         d["flags"] = {1, 2};
       }},
      {"a cluster of a zero quaternion",
       [](nlohmann::json& d) {
         d["clusters"][0]["quaternion"] = {0, 0, 0, 0};
       }},
      {"a cluster without translation",
       [](nlohmann::json& d) { d["clusters"][0].erase("translation_mm"); }},
      {"repeats of text", [](nlohmann::json& d) { d["repeats"] = "many"; }},
      {"refinement not an object", [](nlohmann::json& d) { d["refinement"] = 1; }},
  };
  for (const auto& [what, mutate] : bad) {
    nlohmann::json d = doc;
    mutate(d);
    const StatusOr<PoseRecord> p = PoseRecordFromJson(d);
    ASSERT_FALSE(p.ok()) << what;
    EXPECT_EQ(p.status().reason(), "poses-invalid") << what;
  }
}

}  // namespace
}  // namespace handkin
