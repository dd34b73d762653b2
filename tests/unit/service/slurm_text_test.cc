// What the Slurm executor reads and writes as text (server/service/executor/slurm_text.h), and
// how it runs the cluster's commands (command.h).
#include "server/service/executor/slurm_text.h"

#include <gtest/gtest.h>

#include <chrono>
#include <nlohmann/json.hpp>

#include "server/service/executor/command.h"

namespace handkin {
namespace {

TEST(ArraySpec, RunsOfIndicesBecomeRanges) {
  EXPECT_EQ(ArraySpec({0, 1, 2, 3, 5, 7, 8}), "0-3,5,7-8");
  EXPECT_EQ(ArraySpec({4}), "4");
  EXPECT_EQ(ArraySpec({9, 2, 3}), "2-3,9");
  EXPECT_EQ(ArraySpec({}), "");
}

TEST(TaskStates, SqueueLinesOnePerTaskAndPendingRangesSkipped) {
  TaskStates states;
  ParseSqueueStates(
      "12|0|RUNNING\n12|1|COMPLETED\n12|[2-3]|PENDING\n13|4|FAILED\ngarbage\n|5|\n12|x|RUNNING\n",
      states);
  ASSERT_EQ(states.size(), 3u);
  EXPECT_EQ((states[{"12", 0}]), "RUNNING");
  EXPECT_EQ((states[{"12", 1}]), "COMPLETED");
  EXPECT_EQ((states[{"13", 4}]), "FAILED");
}

TEST(TaskStates, SqueueSaysWhyATaskWaits) {
  TaskStates states, reasons;
  ParseSqueueStates("12|0|PENDING|QOSMaxJobsPerUserLimit\n12|1|RUNNING|None\n12|2|PENDING\n",
                    states, &reasons);
  ASSERT_EQ(states.size(), 3u);
  EXPECT_EQ((states[{"12", 0}]), "PENDING");
  EXPECT_EQ((reasons[{"12", 0}]), "QOSMaxJobsPerUserLimit");
  EXPECT_EQ((states[{"12", 1}]), "RUNNING");
  EXPECT_EQ(reasons.count({"12", 2}), 0u);
}

TEST(TaskStates, SacctFillsInOnlyWhatSqueueDidNotSay) {
  TaskStates states;
  states[{"12", 0}] = "RUNNING";
  ParseSacctStates("12_0|COMPLETED\n12_1|CANCELLED by 0\n12_2.batch|FAILED\n12|FAILED\n", states);
  EXPECT_EQ((states[{"12", 0}]), "RUNNING");
  EXPECT_EQ((states[{"12", 1}]), "CANCELLED by 0");
  EXPECT_EQ(states.count({"12", 2}), 0u);  // a job step, not the task
}

TEST(TaskStates, WhichStatesMeanRunItAgain) {
  for (const char* s : {"FAILED", "TIMEOUT", "NODE_FAIL", "OUT_OF_MEMORY", "CANCELLED by 0",
                        "PREEMPTED", "BOOT_FAIL"})
    EXPECT_TRUE(IsFailedState(s)) << s;
  for (const char* s : {"PENDING", "RUNNING", "COMPLETED", "COMPLETING", "", "FAILEDX"})
    EXPECT_FALSE(IsFailedState(s)) << s;
  for (const char* s : {"PENDING", "RUNNING", "COMPLETING", "SUSPENDED"})
    EXPECT_TRUE(IsActiveState(s)) << s;
  for (const char* s : {"", "COMPLETED", "FAILED", "CANCELLED by 0", "TIMEOUT"})
    EXPECT_FALSE(IsActiveState(s)) << s;
}

nlohmann::json Pose(const std::string& posture, const std::string& bone) {
  return {{"posture", posture},
          {"bone", bone},
          {"rotation", {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}}},
          {"translation_mm", {1.5, 0.0, -2.0}},
          {"centroid_mm", {0.0, 0.0, 0.0}}};
}

TEST(TaskResult, PosesOfTheTasksPostureAreKeptAsWritten) {
  const nlohmann::json doc = {{"poses", {Pose("p01", "MC3"), Pose("p01", "PP3")}}};
  const auto rows = TaskResultPoses(doc.dump(2), "p01", "MC3,PP3");
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  ASSERT_EQ(rows->size(), 2u);
  EXPECT_EQ((*rows)[1].bone, "PP3");
  EXPECT_EQ((*rows)[1].posture, "p01");
  EXPECT_EQ(nlohmann::json::parse((*rows)[0].document), doc["poses"][0]);
}

TEST(TaskResult, AnythingElseIsRefused) {
  const std::string one = nlohmann::json{{"poses", {Pose("p01", "MC3")}}}.dump();
  for (const std::string& text :
       {std::string("not json"), std::string("[]"), std::string(R"({"poses": {}})"),
        std::string(200, '['),
        nlohmann::json{{"poses", {Pose("p02", "MC3")}}}.dump(),  // another posture's
        nlohmann::json{{"poses", {Pose("p01", "MC3"), Pose("p01", "MC3")}}}.dump(),
        nlohmann::json{{"poses", {Pose("p01", "XX9")}}}.dump(),
        nlohmann::json{{"poses", {{{"posture", "p01"}}}}}.dump(),
        std::string(R"({"poses": []})"),                            // a bone not answered
        nlohmann::json{{"poses", {Pose("p01", "PP3")}}}.dump()}) {  // not a bone it was given
    const auto rows = TaskResultPoses(text, "p01", "MC3");
    ASSERT_FALSE(rows.ok()) << text.substr(0, 80);
    EXPECT_EQ(rows.status().reason(), "slurm-result-invalid");
  }
  EXPECT_TRUE(TaskResultPoses(one, "p01", "MC3").ok());
}

TEST(RunCommand, ExitCodeAndBothStreamsWithoutAShell) {
  const auto r = RunCommand({"sh", "-c", "echo out; echo err >&2; exit 3"});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->exit_code, 3);
  EXPECT_EQ(r->out, "out\n");
  EXPECT_EQ(r->err, "err\n");
  // An argument is one argument, whatever it holds.
  const auto echo = RunCommand({"echo", "a; rm -rf /tmp/x $(id)"});
  ASSERT_TRUE(echo.ok());
  EXPECT_EQ(echo->out, "a; rm -rf /tmp/x $(id)\n");
}

TEST(RunCommand, MissingProgramsAndHangsAreErrors) {
  const auto missing = RunCommand({"no-such-program-handkin"});
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().reason(), "command-not-found");
  CommandOptions quick;
  quick.timeout_seconds = 0.3;
  const auto hang = RunCommand({"sleep", "30"}, quick);
  ASSERT_FALSE(hang.ok());
  EXPECT_EQ(hang.status().reason(), "command-timeout");
}

TEST(RunCommand, AChildLeftHoldingTheStreamsDoesNotHoldTheAnswer) {
  // The program exits at once; the background sleep keeps its stdout open for 30 s.
  CommandOptions o;
  o.timeout_seconds = 10;
  const auto start = std::chrono::steady_clock::now();
  const auto r = RunCommand({"sh", "-c", "echo started; sleep 30 & exit 0"}, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->exit_code, 0);
  EXPECT_EQ(r->out, "started\n");
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
}

TEST(RunCommand, OutputBeyondTheLimitIsDropped) {
  CommandOptions small;
  small.max_output_bytes = 1000;
  const auto r = RunCommand({"head", "-c", "100000", "/dev/zero"}, small);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->exit_code, 0);
  EXPECT_EQ(r->out.size(), 1000u);
}

}  // namespace
}  // namespace handkin
