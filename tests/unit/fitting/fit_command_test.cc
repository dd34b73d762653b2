// `handkin fit`: docs/design.md's model JSON from pose JSON or a phantom's truth; bad input one
// error line and a non-zero exit.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/fitting/pose_set.h"
#include "core/geometry/rotation.h"
#include "core/io/pose_set_json.h"
#include "core/phantom/phantom.h"
#include "core/phantom/truth_json.h"
#include "core/phantom/truth_poses.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

class FitCommand : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    const auto r = testing::RunHandkin(
        "phantom --truth-only --quiet --postures 20 --seed 3 --out " + dir_->File("h"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string Truth() { return dir_->File("h/truth.json"); }
  static testing::TempDir* dir_;
};
testing::TempDir* FitCommand::dir_ = nullptr;

TEST_F(FitCommand, PrintsTheModelJsonOfTheTruth) {
  const auto r = testing::RunHandkin(
      "fit --quiet --json --no-loocv --rot-limit 3 --trans-limit 1.5 " + Truth());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto model = nlohmann::json::parse(r.out);
  const PhantomTruth truth = *ReadPhantomTruth(Truth());
  EXPECT_EQ(model["limits"]["rot_deg"], 3.0);
  EXPECT_EQ(model["postures"].size(), 20u);
  ASSERT_EQ(model["joints"].size(), static_cast<size_t>(kJointCount));
  int dof = 0;
  for (const auto& joint : model["joints"]) {
    const Joint j = *JointFromName(joint["name"].get<std::string>());
    const JointTruth& t = truth.joints[Index(j)];
    EXPECT_EQ(joint["type"], NameOf(t.axes.type)) << joint["name"];
    EXPECT_EQ(joint["dof"], InfoOf(t.axes.type).dof);
    EXPECT_EQ(joint["candidates"].size(), 8u);
    EXPECT_LT(joint["discrepancy"]["rot_max_deg"].get<double>(), 1e-4) << joint["name"];
    ASSERT_EQ(joint["axes"].size(), t.axes.axes.size());
    for (size_t k = 0; k < t.axes.axes.size(); ++k) {
      const Eigen::Vector3d d(joint["axes"][k]["direction"][0], joint["axes"][k]["direction"][1],
                              joint["axes"][k]["direction"][2]);
      EXPECT_GT(d.dot(t.axes.axes[k].direction), 1 - 1e-9) << joint["name"];
    }
    for (const auto& c : joint["coordinates"]) {
      EXPECT_EQ(c["name"].get<std::string>().rfind(joint["name"].get<std::string>() + "_", 0), 0u);
    }
    dof += joint["dof"].get<int>();
  }
  EXPECT_EQ(model["dof"], dof);
  EXPECT_EQ(model["chains"].size(), 5u);
}

TEST_F(FitCommand, ReadsPoseJsonAsRegistrationWritesIt) {
  // The truth with registration-like error, as pose JSON in two files (postures split).
  const PoseSet noisy = NoisyTruthPoses(*ReadPhantomTruth(Truth()), DegToRad(1.5), 0.15, 5);
  const nlohmann::json all = PoseSetJson(noisy);
  nlohmann::json first = {{"poses", nlohmann::json::array()}}, second = first;
  for (const auto& pose : all["poses"]) {
    (pose["posture"] < "p11" ? first : second)["poses"].push_back(pose);
  }
  testing::WriteFile(dir_->File("a.json"), first.dump());
  testing::WriteFile(dir_->File("b.json"), second.dump());
  const auto r = testing::RunHandkin("fit --no-loocv --preset simple --pin MCP3=2oia " +
                                     dir_->File("a.json") + " " + dir_->File("b.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("MCP3   2oia"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(pinned)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("limits: 9.0 deg, 6.0 mm"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("[fit] 100%"), std::string::npos) << r.err;  // the progress line
}

TEST_F(FitCommand, ComparesWithThePhantomsTruthAndWritesTheModel) {
  const auto r =
      testing::RunHandkin("fit --quiet --no-loocv --rot-limit 3 --trans-limit 1.5 " + Truth() +
                          " --truth " + Truth() + " --out " + dir_->File("model.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("18 of 18 fitted joints have the true type"), std::string::npos) << r.out;
  const auto model = nlohmann::json::parse(testing::ReadFile(dir_->File("model.json")));
  EXPECT_EQ(model["joints"].size(), static_cast<size_t>(kJointCount));
}

TEST_F(FitCommand, BadInputGivesOneErrorLine) {
  testing::WriteFile(dir_->File("junk.json"), "{not json");
  testing::WriteFile(dir_->File("empty.json"), R"({"poses": []})");
  testing::WriteFile(dir_->File("badbone.json"),
                     R"({"poses": [{"posture": "p01", "bone": "XX9"}]})");
  for (const std::string& args : std::vector<std::string>{
           "fit " + dir_->File("junk.json"), "fit " + dir_->File("missing.json"),
           "fit " + dir_->File("empty.json"), "fit " + dir_->File("badbone.json"),
           "fit --pin MCP3 " + Truth(), "fit --pin MCP3=4x " + Truth(),
           "fit --preset huge " + Truth(), "fit --rot-limit 3 " + Truth(),
           "fit --preset simple --rot-limit 3 --trans-limit 2 " + Truth(),
           "fit --rot-limit -1 --trans-limit 2 " + Truth(), "fit --noise-deg -1 " + Truth(),
           "fit " + Truth() + " " + Truth(), "fit --json --truth " + Truth() + " " + Truth(),
           "fit --truth " + dir_->File("missing.json") + " " + Truth()}) {
    const auto r = testing::RunHandkin(args + " --quiet");
    EXPECT_EQ(r.exit_code, 1) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << args;
  }
}

}  // namespace
}  // namespace handkin
