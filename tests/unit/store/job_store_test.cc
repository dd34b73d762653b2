// The SQLite store and the durable job queue, on a real database file: migrations, leases,
// workers that die, cancellation, and two connections competing for the same jobs.
#include "server/store/job_store.h"

#include <gtest/gtest.h>

#include <atomic>
#include <set>
#include <thread>

#include "server/store/database.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

class FakeClock {
 public:
  double now = 1000;
  Clock Get() {
    return [this] { return now; };
  }
};

class JobStoreTest : public ::testing::Test {
 protected:
  void SetUp() override { db_ = Database::Open(dir_.File("handkin.db")).value(); }
  testing::TempDir dir_;
  std::unique_ptr<Database> db_;
  FakeClock clock_;
};

TEST_F(JobStoreTest, OpeningAppliesEveryMigrationOnce) {
  EXPECT_EQ(db_->SchemaVersion().value(), Migrations().back().number);
  db_.reset();
  // Again, on the same file: nothing to apply, nothing lost.
  db_ = Database::Open(dir_.File("handkin.db")).value();
  EXPECT_EQ(db_->SchemaVersion().value(), Migrations().back().number);
  EXPECT_EQ(db_->IntegrityCheck().value(), "ok");
  Statement mode = db_->Prepare("PRAGMA journal_mode");
  ASSERT_TRUE(mode.Step().value());
  EXPECT_EQ(mode.Text(0), "wal");
}

TEST_F(JobStoreTest, RefusesADatabaseFromANewerHandkin) {
  ASSERT_TRUE(db_->Exec("PRAGMA user_version = 999").ok());
  db_.reset();
  const auto again = Database::Open(dir_.File("handkin.db"));
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.status().reason(), "database-schema");
}

TEST_F(JobStoreTest, AJobRunsFromQueuedToSucceeded) {
  JobStore jobs(*db_, clock_.Get());
  const Job queued = jobs.Enqueue({.kind = "fit", .params = R"({"preset": "simple"})"}).value();
  EXPECT_EQ(queued.state, JobState::kQueued);
  EXPECT_EQ(queued.attempts, 0);

  const auto claimed = jobs.Claim("w1", 30).value();
  ASSERT_TRUE(claimed.has_value());
  EXPECT_EQ(claimed->id, queued.id);
  EXPECT_EQ(claimed->state, JobState::kRunning);
  EXPECT_EQ(claimed->attempts, 1);
  EXPECT_EQ(claimed->lease_owner, "w1");
  EXPECT_FALSE(jobs.Claim("w2", 30).value().has_value());  // nothing else to do

  ASSERT_TRUE(jobs.Heartbeat(queued.id, "w1", 3, 10, "MCP2 2oia", 30).ok());
  Job seen = jobs.Get(queued.id).value();
  EXPECT_EQ(seen.progress_done, 3);
  EXPECT_EQ(seen.progress_total, 10);
  EXPECT_EQ(seen.message, "MCP2 2oia");

  ASSERT_TRUE(jobs.Succeed(queued.id, "w1", R"({"model": "m1"})").ok());
  seen = jobs.Get(queued.id).value();
  EXPECT_EQ(seen.state, JobState::kSucceeded);
  EXPECT_EQ(seen.result, R"({"model": "m1"})");
  EXPECT_EQ(seen.progress_done, 10);
  EXPECT_FALSE(seen.lease_owner.has_value());
  // Finished is final: no second result, no cancel.
  EXPECT_EQ(jobs.Succeed(queued.id, "w1", "{}").reason(), "job-lease-lost");
  EXPECT_EQ(jobs.Cancel(queued.id).status().reason(), "job-finished");
}

TEST_F(JobStoreTest, AJobWhoseWorkerDiedIsClaimedAgainAfterItsLease) {
  JobStore jobs(*db_, clock_.Get());
  const Job job = jobs.Enqueue({.kind = "registration", .max_attempts = 2}).value();
  ASSERT_TRUE(jobs.Claim("dead", 30).value().has_value());

  clock_.now += 29;  // the lease still holds
  EXPECT_FALSE(jobs.Claim("w2", 30).value().has_value());
  clock_.now += 2;  // it ran out
  const auto again = jobs.Claim("w2", 30).value();
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->attempts, 2);
  EXPECT_EQ(again->lease_owner, "w2");
  // The dead worker, should it wake, can no longer report or finish.
  EXPECT_EQ(jobs.Heartbeat(job.id, "dead", 1, 2, "", 30).reason(), "job-lease-lost");
  EXPECT_EQ(jobs.Succeed(job.id, "dead", "{}").reason(), "job-lease-lost");

  // The second worker dies too: with its attempts used up the job fails, with a reason.
  clock_.now += 31;
  EXPECT_FALSE(jobs.Claim("w3", 30).value().has_value());
  const Job failed = jobs.Get(job.id).value();
  EXPECT_EQ(failed.state, JobState::kFailed);
  ASSERT_TRUE(failed.error.has_value());
  EXPECT_NE(failed.error->find("job-attempts-exhausted"), std::string::npos);
}

TEST_F(JobStoreTest, CancellingQueuedAndRunningJobs) {
  JobStore jobs(*db_, clock_.Get());
  const Job waiting = jobs.Enqueue({.kind = "fit"}).value();
  EXPECT_EQ(jobs.Cancel(waiting.id).value().state, JobState::kCancelled);

  const Job running = jobs.Enqueue({.kind = "fit"}).value();
  ASSERT_TRUE(jobs.Claim("w1", 30).value().has_value());
  const Job requested = jobs.Cancel(running.id).value();
  EXPECT_EQ(requested.state, JobState::kRunning);  // until its worker notices
  EXPECT_TRUE(requested.cancel_requested);
  EXPECT_EQ(jobs.Heartbeat(running.id, "w1", 1, 5, "", 30).code(), StatusCode::kCancelled);
  ASSERT_TRUE(jobs.AcknowledgeCancel(running.id, "w1").ok());
  EXPECT_EQ(jobs.Get(running.id).value().state, JobState::kCancelled);

  EXPECT_EQ(jobs.Cancel("nope").status().code(), StatusCode::kNotFound);
}

TEST_F(JobStoreTest, ReleasedJobsAreQueuedAgainWithoutSpendingAnAttempt) {
  JobStore jobs(*db_, clock_.Get());
  const Job job = jobs.Enqueue({.kind = "fit", .max_attempts = 1}).value();
  ASSERT_TRUE(jobs.Claim("stopping", 30).value().has_value());
  ASSERT_TRUE(jobs.Release(job.id, "stopping").ok());
  const Job released = jobs.Get(job.id).value();
  EXPECT_EQ(released.state, JobState::kQueued);
  EXPECT_EQ(released.attempts, 0);
  EXPECT_TRUE(jobs.Claim("next", 30).value().has_value());
}

// Two registrations of one hand would register the same postures twice: the second waits
// until the first ends (or its worker is lost), while other hands and other kinds go on.
TEST_F(JobStoreTest, AHandsSecondRegistrationWaitsWhileItsFirstRuns) {
  JobStore jobs(*db_, clock_.Get());
  const Job first = jobs.Enqueue({.kind = "registration", .hand_id = "h1"}).value();
  clock_.now += 1;
  const Job second = jobs.Enqueue({.kind = "registration", .hand_id = "h1"}).value();
  clock_.now += 1;
  const Job other = jobs.Enqueue({.kind = "registration", .hand_id = "h2"}).value();
  clock_.now += 1;
  const Job ingest = jobs.Enqueue({.kind = "ingest", .hand_id = "h1"}).value();
  EXPECT_TRUE(jobs.AnyQueued(JobKind::kRegistration, "h1").value());
  EXPECT_EQ(jobs.Claim("w1", 30).value()->id, first.id);
  EXPECT_EQ(jobs.Claim("w2", 30).value()->id, other.id) << "h1's second waits";
  EXPECT_EQ(jobs.Claim("w3", 30).value()->id, ingest.id);
  EXPECT_FALSE(jobs.Claim("w4", 30).value().has_value());
  // The first's worker is lost: its lease runs out, and the older job is taken over first.
  clock_.now += 31;
  EXPECT_EQ(jobs.Claim("w4", 30).value()->id, first.id);
  ASSERT_TRUE(jobs.Succeed(first.id, "w4", "{}").ok());
  EXPECT_EQ(jobs.Claim("w5", 30).value()->id, second.id);
  EXPECT_FALSE(jobs.AnyQueued(JobKind::kRegistration, "h1").value());
}

TEST_F(JobStoreTest, TwoConnectionsNeverClaimTheSameJob) {
  constexpr int kJobs = 60;
  {
    JobStore jobs(*db_);
    for (int i = 0; i < kJobs; ++i) ASSERT_TRUE(jobs.Enqueue({.kind = "fit"}).ok());
  }
  std::mutex m;
  std::multiset<std::string> claimed;
  std::atomic<int> errors{0};
  auto worker = [&](const std::string& name) {
    auto db = Database::Open(dir_.File("handkin.db")).value();
    JobStore jobs(*db);
    while (true) {
      auto job = jobs.Claim(name, 60);
      if (!job.ok()) {
        ++errors;
        return;
      }
      if (!job->has_value()) return;
      if (!jobs.Succeed((*job)->id, name, "{}").ok()) ++errors;
      std::lock_guard lock(m);
      claimed.insert((*job)->id);
    }
  };
  std::thread a(worker, "a"), b(worker, "b");
  a.join();
  b.join();
  EXPECT_EQ(errors.load(), 0);
  EXPECT_EQ(claimed.size(), static_cast<size_t>(kJobs));
  EXPECT_EQ(std::set<std::string>(claimed.begin(), claimed.end()).size(),
            static_cast<size_t>(kJobs));
  EXPECT_EQ(db_->IntegrityCheck().value(), "ok");
}

TEST_F(JobStoreTest, ListsNewestFirstAndByHand) {
  JobStore jobs(*db_, clock_.Get());
  for (int i = 0; i < 5; ++i) {
    clock_.now += 1;
    ASSERT_TRUE(jobs.Enqueue({.kind = "fit", .hand_id = i % 2 ? "h1" : "h2"}).ok());
  }
  const std::vector<Job> all = jobs.List(std::nullopt, 10, 0).value();
  ASSERT_EQ(all.size(), 5u);
  EXPECT_GT(all[0].created_at, all[4].created_at);
  EXPECT_EQ(jobs.List("h1", 10, 0).value().size(), 2u);
  EXPECT_EQ(jobs.List(std::nullopt, 2, 4).value().size(), 1u);
}

}  // namespace
}  // namespace handkin
