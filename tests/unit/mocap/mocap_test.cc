// Motion capture as a second source (Section II-F): segment poses from marker triples, the
// MoCap joint set, and the t-test that compares the two sources' residuals.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "api/json/report_json.h"
#include "core/fitting/chain_fit.h"
#include "core/fitting/hand_fit.h"
#include "core/geometry/rotation.h"
#include "core/io/model_json.h"
#include "core/mocap/comparison.h"
#include "core/mocap/phantom_markers.h"
#include "core/mocap/segment_poses.h"
#include "core/phantom/truth_poses.h"
#include "core/util/thread_pool.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

const PhantomTruth& Truth() {
  static const PhantomTruth truth = [] {
    ThreadPool pool;
    PhantomOptions o;
    o.seed = 7;
    o.postures.count = 19;  // the paper's MoCap recording: a reference and 19 others
    o.model.sdf_spacing_mm = 1.0;
    return SimulateTruth(o, pool).value();
  }();
  return truth;
}

MarkerTrajectories Markers(double artefact_mm, double noise_mm) {
  PhantomMarkerOptions o;
  o.skin_artefact_mm = artefact_mm;
  o.noise_mm = noise_mm;
  return SimulatePhantomMarkers(Truth(), o).value();
}

TEST(SegmentPoses, NoiseFreeMarkersGiveTheTruePoses) {
  const SegmentPoses s = ComputeSegmentPoses(Markers(0, 0), {}).value();
  EXPECT_EQ(s.postures, 19);
  EXPECT_EQ(s.segments.size(), 17u);  // 19 bones, MC3-MC5 one palm
  EXPECT_TRUE(s.skipped.empty());
  double worst_rad = 0, worst_mm = 0;
  for (size_t p = 1; p < Truth().postures.size(); ++p) {
    const TruthPosture& t = Truth().postures[p];
    for (const BoneInfo& b : AllBones()) {
      const BonePose* pose = s.poses.Find(fmt::format("f{}", p + 1), b.bone);
      ASSERT_NE(pose, nullptr) << b.name;
      // The palm segment rides on MC4: MC3 and MC5 take its motion.
      const bool palm = b.bone == Bone::kMC3 || b.bone == Bone::kMC5;
      const RigidTransform& truth = t.poses[Index(palm ? Bone::kMC4 : b.bone)];
      worst_rad = std::max(worst_rad, AngDist(pose->motion.rotation, truth.rotation));
      const Eigen::Vector3d c = pose->centroid;
      worst_mm = std::max(worst_mm, (pose->motion * c - truth * c).norm());
    }
  }
  EXPECT_LT(worst_rad, 1e-6);
  EXPECT_LT(worst_mm, 1e-6);
}

TEST(SegmentPoses, FramesByNumberOrTimeAndMarkerNamesOverridden) {
  MarkerTrajectories m = Markers(0, 0);
  SegmentPoseOptions o;
  o.reference.time = 0.0;
  o.postures = {{.frame = 3, .time = std::nullopt}, {.frame = std::nullopt, .time = 0.05}};
  const SegmentPoses s = ComputeSegmentPoses(m, o).value();
  EXPECT_EQ(s.poses.postures(), (std::vector<std::string>{"f3", "f6"}));

  // A lab's own names: rename PP2's markers in the file, then tell the set.
  for (int k = 0; k < 3; ++k)
    m.markers[*m.MarkerIndex(fmt::format("PP2_{}", k + 1))] = fmt::format("idx_prox_{}", k);
  EXPECT_EQ(ComputeSegmentPoses(m, o).value().poses.Find("f3", Bone::kPP2), nullptr);
  o.markers = MarkerSet::Parse("PP2=idx_prox_0,idx_prox_1,idx_prox_2").value();
  EXPECT_NE(ComputeSegmentPoses(m, o).value().poses.Find("f3", Bone::kPP2), nullptr);

  EXPECT_EQ(MarkerSet::Parse("PP2=a,b").status().reason(), "markers-invalid");
  EXPECT_EQ(MarkerSet::Parse("XX9=a,b,c").status().reason(), "markers-invalid");
  EXPECT_EQ(MarkerSet::Parse("MC3=a,b,c").status().reason(), "markers-invalid");
  o.postures = {{.frame = 999, .time = std::nullopt}};
  EXPECT_EQ(ComputeSegmentPoses(m, o).status().reason(), "mocap-frames-invalid");
  o.postures = {{.frame = 1, .time = std::nullopt}};  // the reference itself
  EXPECT_EQ(ComputeSegmentPoses(m, o).status().reason(), "mocap-frames-invalid");
  m.markers.assign(m.markers.size(), "");
  for (size_t i = 0; i < m.markers.size(); ++i) m.markers[i] = fmt::format("other{}", i);
  EXPECT_EQ(ComputeSegmentPoses(m, {}).status().reason(), "markers-missing");
}

TEST(SegmentPoses, AMarkerLostInAFrameLeavesOnlyThatPoseOut) {
  MarkerTrajectories m = Markers(0, 0);
  m.positions[4][*m.MarkerIndex("PM3_2")] = Eigen::Vector3d::Constant(NAN);
  const SegmentPoses s = ComputeSegmentPoses(m, {}).value();
  EXPECT_EQ(s.poses.Find("f5", Bone::kPM3), nullptr);
  EXPECT_NE(s.poses.Find("f5", Bone::kPD3), nullptr);
  ASSERT_EQ(s.skipped.size(), 1u);
  EXPECT_NE(s.skipped[0].find("PM3"), std::string::npos);
}

TEST(TTest, MatchesStudentsSleepData) {
  // R: t.test(extra ~ group, data = sleep, var.equal = TRUE): t = -1.8608, df = 18,
  // p-value = 0.07919.
  const std::vector<double> a = {0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0};
  const std::vector<double> b = {1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4};
  const TTest t = UnpairedTTest(a, b).value();
  EXPECT_NEAR(t.t, -1.8608, 1e-4);
  EXPECT_EQ(t.df, 18);
  EXPECT_NEAR(t.p, 0.07919, 1e-5);
  EXPECT_NEAR(UnpairedTTest(b, a).value().p, t.p, 1e-15);  // two-tailed
  EXPECT_DOUBLE_EQ(UnpairedTTest(a, a).value().p, 1.0);
  EXPECT_FALSE(UnpairedTTest({1.0}, b).ok());
}

nlohmann::json FitModel(const PoseSet& poses, const char* preset) {
  ThreadPool pool;
  HandFitOptions o = HandFitOptions::Preset(preset).value();
  o.joint.loocv = false;
  const HandFit fit = FitHand(poses, o, pool, NoProgress()).value();
  const std::vector<FingerChainFit> chains = FitFingerChains(fit, poses, {}, pool);
  return ModelJson(ModelOf(fit, poses, {.id = preset, .hand = "h", .chains = &chains}));
}

// What the service does with a stored model: decode it once.
Model Decoded(const nlohmann::json& document) {
  return ModelFromJson(document).value();
}

TEST(MocapModel, TheMocapSetFitsOnePalmJointAndThePaperTypes) {
  const SegmentPoses s = ComputeSegmentPoses(Markers(2, 0.1), {}).value();
  const nlohmann::json model = FitModel(s.poses, "mocap");
  for (const auto& j : model["joints"]) {
    const std::string name = j["name"];
    if (name == "IMC3" || name == "IMC5") {
      EXPECT_FALSE(j["fitted"].get<bool>()) << name;
      continue;
    }
    ASSERT_TRUE(j["fitted"].get<bool>()) << name;
    const std::string expected = name == "CMC1" ? "2na" : name.rfind("MCP", 0) == 0 ? "2oia" : "1a";
    EXPECT_EQ(j["type"], expected) << name;
  }
  EXPECT_EQ(model["dof"].get<int>(), 1 + 2 + 5 * 2 + 9);  // palm, CMC1, MCPs, the rest
}

// Raising the skin artefact raises the MoCap model's residuals; against MRI-like poses of the
// same hand the comparison's t-test reports it.
TEST(MocapComparison, ResidualsGrowWithTheSkinArtefact) {
  const Model mri = Decoded(FitModel(NoisyTruthPoses(Truth(), DegToRad(0.5), 0.05, 3), "mocap"));
  std::vector<double> rot, trans;
  nlohmann::json last;
  std::optional<Comparison> last_comparison;
  for (double artefact : {0.0, 3.0, 8.0}) {
    const SegmentPoses s = ComputeSegmentPoses(Markers(artefact, 0.05), {}).value();
    last_comparison = CompareModels(mri, Decoded(FitModel(s.poses, "mocap"))).value();
    const nlohmann::json c = ComparisonJson(*last_comparison);
    ASSERT_EQ(c["comparisons"].size(), 4u);
    rot.push_back(c["comparisons"][0]["mocap"]["mean"].get<double>());
    trans.push_back(c["comparisons"][1]["mocap"]["mean"].get<double>());
    EXPECT_EQ(c["comparisons"][0]["mri"]["n"], c["comparisons"][0]["mocap"]["n"]);
    last = c;
  }
  EXPECT_LT(rot[0], rot[1]);
  EXPECT_LT(rot[1], rot[2]);
  EXPECT_LT(trans[0], trans[2]);
  // 8 mm of skin sliding is far beyond MRI-level error: significant for single joints.
  EXPECT_TRUE(last["comparisons"][0]["significant"].get<bool>()) << last.dump(1);
  EXPECT_LT(last["comparisons"][0]["p"].get<double>(), 0.05);
  EXPECT_EQ(last["joints"].size(), 15u);
  const std::string html = ComparisonHtml(*last_comparison);
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_NE(html.find("MoCap"), std::string::npos);
  // Models that share no finger or thumb joint have nothing to compare.
  EXPECT_EQ(CompareModels(Model(), mri).status().reason(), "comparison-empty");
}

// The offline path: handkin phantom writes mocap.trc, handkin mocap turns it into pose JSON,
// handkin fit --preset mocap fits it, handkin compare-sources compares with an MRI-like fit.
TEST(MocapCommands, TheOfflinePathFromMarkersToTheComparison) {
  testing::TempDir dir;
  const auto run = [](const std::string& args) {
    const auto r = testing::RunHandkin(args);
    EXPECT_EQ(r.exit_code, 0) << args << "\n" << r.err;
    return r;
  };
  const std::string ph = dir.File("ph");
  run(fmt::format("phantom --truth-only --quiet --postures 10 --seed 5 --out {}", ph));
  const auto poses =
      run(fmt::format("mocap {}/mocap.trc --reference-frame 1 --out {}/poses.json", ph, ph));
  EXPECT_NE(poses.err.find("17 segments, 10 postures"), std::string::npos) << poses.err;
  run(fmt::format(
      "fit {0}/poses.json --preset mocap --no-loocv --quiet --json --out {0}/mocap.json", ph));
  run(
      fmt::format("fit {0}/truth.json --noise-deg 0.5 --noise-mm 0.05 --preset mocap --no-loocv "
                  "--quiet --json --out {0}/mri.json",
                  ph));
  const auto c =
      run(fmt::format("compare-sources {0}/mri.json {0}/mocap.json --html {0}/c.html", ph));
  const nlohmann::json comparison = nlohmann::json::parse(c.out);
  EXPECT_EQ(comparison["comparisons"].size(), 4u);
  EXPECT_NE(testing::ReadFile(ph + "/c.html").find("<svg"), std::string::npos);

  const auto bad = testing::RunHandkin(fmt::format("mocap {}/mocap.trc --frames 2,99", ph));
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("mocap-frames-invalid"), std::string::npos) << bad.err;
  testing::WriteFile(dir.File("junk.trc"), "PathFileType 4\n");
  EXPECT_EQ(testing::RunHandkin("mocap " + dir.File("junk.trc")).exit_code, 1);
}

}  // namespace
}  // namespace handkin
