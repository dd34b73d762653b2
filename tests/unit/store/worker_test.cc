// Workers survive their jobs: a job whose parameters would crash the process (queued by an
// older server, or written into the database by hand) fails with a problem, and the next job
// runs.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "core/io/json_parse.h"
#include "core/volume/volume.h"
#include "server/service/jobs/job_kind.h"
#include "server/service/sqlite_backend.h"
#include "server/service/workers.h"
#include "server/store/job_store.h"
#include "server/store/user_store.h"
#include "tests/support/temp_dir.h"
#include "tests/support/volumes.h"

namespace handkin {
namespace {

class Workers : public ::testing::Test {
 protected:
  void SetUp() override { backend_ = SqliteBackend::Open(dir_.File("data")).value(); }
  Job Enqueue(const std::string& kind, const std::string& params) {
    Database& db = *backend_->Db().value();
    return JobStore(db).Enqueue({.kind = kind, .hand_id = "h", .params = params}).value();
  }
  // Claims the next job and runs it to its end; its final row.
  Job RunNext() {
    Database& db = *backend_->Db().value();
    const std::optional<Job> job = JobStore(db).Claim("w1", 30).value();
    EXPECT_TRUE(job.has_value());
    const std::atomic<bool> stopping{false};
    RunJob(*backend_, *job, "w1", WorkerOptions{.workers = 1, .threads_per_worker = 1}, stopping);
    return JobStore(db).Get(job->id).value();
  }

  // A fit job claimed by "w1" with a lease of kLease seconds, as a worker holds it.
  static constexpr double kLease = 0.6;
  Job ClaimedJob() {
    Enqueue("fit", "{}");
    const std::optional<Job> job = JobStore(*backend_->Db().value()).Claim("w1", kLease).value();
    EXPECT_TRUE(job.has_value());
    return job.value_or(Job{});
  }

  testing::TempDir dir_;
  std::unique_ptr<SqliteBackend> backend_;
  const std::atomic<bool> stopping_{false};
};

TEST_F(Workers, PoisonedParametersFailTheJobNotTheProcess) {
  struct Case {
    const char* kind;
    const char* params;
    const char* reason;
  };
  for (const Case& c : {
           Case{"registration", R"({"reference_posture": "p00", "repeats": 2147483648})",
                "registration-invalid"},
           Case{"registration", R"({"reference_posture": "p00", "repeats": 1000000000})",
                "registration-invalid"},
           Case{"registration", R"({"repeats": 5})", "job-params-invalid"},
           Case{"ingest", R"({"posture": 7})", "job-params-invalid"},
           Case{"ingest", "not json", "json-malformed"},
           Case{"fit", "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[",
                "json-too-deep"},
           Case{"no-such-kind", "{}", "job-kind-unknown"},
       }) {
    SCOPED_TRACE(c.params);
    Enqueue(c.kind, c.params);
    const Job done = RunNext();
    EXPECT_EQ(done.state, JobState::kFailed);
    ASSERT_TRUE(done.error);
    EXPECT_NE(done.error->find(c.reason), std::string::npos) << *done.error;
  }
}

// Every kind of job the service enqueues has a runner in the table.
TEST(JobKinds, EveryKindHasItsRunner) {
  for (JobKind kind : {JobKind::kIngest, JobKind::kRegistration, JobKind::kFit}) {
    const JobKindEntry* entry = FindJobKind(NameOf(kind));
    ASSERT_NE(entry, nullptr) << NameOf(kind);
    EXPECT_EQ(entry->kind, kind);
    EXPECT_NE(entry->run, nullptr);
  }
  EXPECT_EQ(FindJobKind("no-such-kind"), nullptr);
}

// A runner that works longer than a lease between two progress reports keeps its job: the
// lease is renewed behind it, and only when nobody renews it does another worker take over.
TEST_F(Workers, ALeaseIsKeptWhileTheRunnerWorksBetweenReports) {
  Database& db = *backend_->Db().value();
  const Job job = ClaimedJob();
  JobProgress progress(*backend_, job, "w1", kLease, stopping_);
  {
    const LeaseKeeper keeper(progress);
    std::this_thread::sleep_for(std::chrono::duration<double>(3 * kLease));
    EXPECT_FALSE(JobStore(db).Claim("w2", kLease).value().has_value())
        << "the job was taken over while its runner was still working";
    EXPECT_FALSE(progress.IsCancelled());
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(2 * kLease));
  const std::optional<Job> taken = JobStore(db).Claim("w2", kLease).value();
  ASSERT_TRUE(taken.has_value()) << "without a keeper the lease runs out";
  EXPECT_EQ(taken->id, job.id);
}

// A job of two phases (a registration's labelled postures, then its image-only ones) reports
// one count over both, each phase's own counts scaled into its span - so that a script polling
// it sees the progress only grow, even where a phase counts more than the job planned for it
// (a re-attached Slurm run counts the tasks an earlier run finished).
TEST_F(Workers, ProgressIsCountedAcrossAJobsPhases) {
  Database& db = *backend_->Db().value();
  const Job job = ClaimedJob();
  JobProgress progress(*backend_, job, "w1", kLease, stopping_);
  const auto stored = [&] {
    const Job j = JobStore(db).Get(job.id).value();
    return std::pair{j.progress_done, j.progress_total};
  };
  using Count = std::pair<int64_t, int64_t>;
  {
    const PhaseScope labelled(progress, 0, 4, 10);
    progress.Report(3, 4, "p03");
    EXPECT_EQ(stored(), (Count{3, 10}));
    progress.Report(7, 8, "a run that counts more tasks than planned");
    EXPECT_EQ(stored(), (Count{3, 10}));
    progress.Report(9, 8, "beyond its own total");
    EXPECT_EQ(stored(), (Count{4, 10}));
  }
  {
    const PhaseScope images(progress, 4, 6, 10);
    progress.Report(0, 1, "preparing the reference's templates");
    EXPECT_EQ(stored(), (Count{4, 10}));
    progress.Update(6, 6, "p07");  // a phase's end is never held back by the rate limit
    EXPECT_EQ(stored(), (Count{10, 10}));
  }
  progress.Report(1, 2, "after the phases, as given");
  EXPECT_EQ(stored(), (Count{1, 2}));
}

// A cancel is seen by the keeper's renewal, without the runner reporting anything.
TEST_F(Workers, ACancelReachesARunnerThatDoesNotReport) {
  const Job job = ClaimedJob();
  JobProgress progress(*backend_, job, "w1", kLease, stopping_);
  const LeaseKeeper keeper(progress);
  ASSERT_TRUE(JobStore(*backend_->Db().value()).Cancel(job.id).ok());
  for (int i = 0; i < 50 && !progress.IsCancelled(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_TRUE(progress.IsCancelled());
  EXPECT_EQ(progress.stop_status().code(), StatusCode::kCancelled);
}

// A label table set while a posture's ingest is already claimed queues another ingest
// (the claimed one may have resolved the files before the change), and both count the bones
// as the posture is read now; one that finds the files changed after it resolved them writes
// nothing (its result says "stale").
TEST_F(Workers, ALabelTableSetWhileAnIngestRunsQueuesAnother) {
  Database& db = *backend_->Db().value();
  const NewUser user = UserStore(db).Create("alice", false).value();
  const api::Principal who{user.user.id, "alice", false};
  const Hand hand = backend_->CreateHand(who, {.name = "h1"}).value();
  const Grid grid = testing::ObliqueGrid({40, 12, 12});
  std::vector<uint8_t> labels;
  for (int64_t v : testing::SlabLabels(grid, kBoneCount)) labels.push_back(static_cast<uint8_t>(v));
  const std::string map = dir_.File("p01_labels.nii.gz");
  ASSERT_TRUE(WriteNifti<uint8_t>(map, grid, labels, {}).ok());
  const int64_t size = static_cast<int64_t>(std::filesystem::file_size(map));
  ASSERT_TRUE(
      backend_->PutPostureFile(who, hand.id, "p01", "labels", {map, size, ""}, std::nullopt).ok());
  const std::optional<Job> first = JobStore(db).Claim("w1", 30).value();
  ASSERT_TRUE(first.has_value());
  ASSERT_EQ(first->kind, "ingest");

  // The lab's table names the same values the other way round: every bone changes.
  std::string table = "# ITK-SnAP Label Description File\n";
  for (int v = 1; v <= kBoneCount; ++v) {
    table += fmt::format("{} 255 0 0 1 1 1 \"{}\"\n", v, NameOf(static_cast<Bone>(kBoneCount - v)));
  }
  const std::string table_file = dir_.File("labels.txt");
  std::ofstream(table_file) << table;
  const nlohmann::json answer =
      backend_->SetLabelTable(who, hand.id, api::Upload{table_file, 0, ""}).value();
  EXPECT_EQ(answer["reingested_postures"], 1) << answer.dump();

  const std::atomic<bool> stopping{false};
  const WorkerOptions options{.workers = 1, .threads_per_worker = 1};
  RunJob(*backend_, *first, "w1", options, stopping);
  const Job overtaken = JobStore(db).Get(first->id).value();
  ASSERT_EQ(overtaken.state, JobState::kSucceeded) << overtaken.error.value_or("");
  const nlohmann::json result = ParseJson(*overtaken.result).value();
  EXPECT_EQ(result["stale"], false) << *overtaken.result;
  EXPECT_EQ(result["points"].size(), static_cast<size_t>(kBoneCount));
  // The posture is read with the lab's table: value 1 is what it calls PD5.
  const std::string mapping = backend_->GetPosture(who, hand.id, "p01")->label_mapping.value_or("");
  EXPECT_NE(mapping.find("PD5:1"), std::string::npos) << mapping;

  const Job again = RunNext();
  ASSERT_EQ(again.state, JobState::kSucceeded) << again.error.value_or("");
  const nlohmann::json ingest =
      ParseJson(backend_->GetPosture(who, hand.id, "p01")->ingest).value();
  ASSERT_TRUE(ingest.contains("points")) << ingest.dump();
  EXPECT_EQ(ingest["points"].size(), static_cast<size_t>(kBoneCount));
}

}  // namespace
}  // namespace handkin
