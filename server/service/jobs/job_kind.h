// The kinds of job the workers run, as one table: each kind's runner in its own file
// (ingest_job.cc, registration_job.cc, fit_job.cc), registered in job_kinds.cc. The worker
// loop (server/service/workers.cc) knows none of them: it claims a job, finds its kind here
// and records what the runner returns. A runner's result is the job's "result" document; an
// error Status fails the job with that problem.
//
// Runners must be idempotent (results keyed by what they describe, replaced rather than
// added): a job whose worker died after the work but before recording it runs again.
#pragma once

#include <atomic>
#include <chrono>
#include <mutex>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>

#include "core/util/parallel.h"
#include "core/util/progress.h"
#include "core/util/status.h"
#include "server/service/sqlite_backend.h"
#include "server/store/job_store.h"

namespace handkin {

// A job's Progress: reports to the queue at most every half second (which renews the lease)
// and turns a cancel request, a lost lease or a stopping server into IsCancelled().
class JobProgress : public Progress {
 public:
  JobProgress(JobStore& jobs, const Job& job, const std::string& worker, double lease,
              const std::atomic<bool>& stopping)
      : jobs_(jobs), job_(job), worker_(worker), lease_(lease), stopping_(stopping) {}

  void Update(int64_t done, int64_t total, std::string_view message) override;
  bool IsCancelled() const override { return stop_ || stopping_; }

  // Work is counted across phases: `base` units are done before this phase's.
  void SetPhase(int64_t base, int64_t total);
  // Reports now (not rate-limited).
  void Report(int64_t done, int64_t total, std::string_view message);
  // Why the job was told to stop (kCancelled, "job-lease-lost"), or OK.
  const Status& stop_status() const { return stop_status_; }

 private:
  JobStore& jobs_;
  const Job& job_;
  std::string worker_;
  double lease_;
  const std::atomic<bool>& stopping_;
  std::mutex mutex_;
  std::chrono::steady_clock::time_point last_{};
  int64_t base_ = 0, base_total_ = 0;
  std::atomic<bool> stop_{false};
  Status stop_status_;
};

// What a runner is given: the service, the database (this worker's connection), the job as
// claimed, where to report progress, and the worker's threads.
struct JobContext {
  SqliteBackend& backend;
  Database& db;
  const Job& job;
  JobProgress& progress;
  ParallelFor& pool;
};

struct JobKindEntry {
  JobKind kind;
  StatusOr<nlohmann::json> (*run)(JobContext& context);
};

// Every kind, in JobKind's order.
std::span<const JobKindEntry> JobKinds();
// The entry of a stored kind name, or null (a job queued by a newer server, or by hand).
const JobKindEntry* FindJobKind(std::string_view name);

// The runners (one file each).
StatusOr<nlohmann::json> RunIngestJob(JobContext& context);
StatusOr<nlohmann::json> RunRegistrationJob(JobContext& context);
StatusOr<nlohmann::json> RunFitJob(JobContext& context);

}  // namespace handkin
