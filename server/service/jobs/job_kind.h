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
#include <condition_variable>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <thread>
#include <utility>

#include "core/util/parallel.h"
#include "core/util/progress.h"
#include "core/util/status.h"
#include "server/service/sqlite_backend.h"
#include "server/store/job_store.h"

namespace handkin {

// A job's Progress: reports to the queue at most every half second (which renews the lease)
// and turns a cancel request, a lost lease or a stopping server into IsCancelled(). Safe to
// call from any thread: each report goes through that thread's own database connection.
class JobProgress : public Progress {
 public:
  JobProgress(SqliteBackend& backend, const Job& job, const std::string& worker, double lease,
              const std::atomic<bool>& stopping)
      : backend_(backend), job_(job), worker_(worker), lease_(lease), stopping_(stopping) {}

  void Update(int64_t done, int64_t total, std::string_view message) override;
  bool IsCancelled() const override { return stop_ || stopping_; }

  // Work is counted across phases: this phase spans units [base, base + width) of the job's
  // `total`, and whatever it reports as done of its own total (Update and Report both) is
  // scaled into that span - so the count only grows, however a phase counts its own work (a
  // re-attached Slurm run counts tasks an earlier run finished). A total of 0 ends the
  // phases: reports are stored as given. PhaseScope sets one for a block.
  void SetPhase(int64_t base, int64_t width, int64_t total);
  // Reports now (not rate-limited).
  void Report(int64_t done, int64_t total, std::string_view message);
  // Renews the lease while the work is between reports (the progress stays as reported).
  void Renew();
  // Tells the runner to stop (IsCancelled) for this reason, unless it was told already.
  void Stop(const Status& why);
  // Why the job was told to stop (kCancelled, "job-lease-lost", a database failure), or OK.
  // Read it after the runner has returned.
  const Status& stop_status() const { return stop_status_; }
  // Whether the job's owner asked it to stop (not the server stopping, not a lost lease): work
  // handed to others (Slurm tasks) is then cancelled too, and otherwise left to run.
  bool CancelRequested();
  double lease_seconds() const { return lease_; }

 private:
  SqliteBackend& backend_;
  const Job& job_;
  std::string worker_;
  double lease_;
  const std::atomic<bool>& stopping_;
  std::mutex mutex_;  // the rate limit and the phase
  std::chrono::steady_clock::time_point last_{};
  int64_t base_ = 0, width_ = 0, phases_total_ = 0;
  std::mutex report_mutex_;  // stop_status_
  std::atomic<bool> stop_{false};
  Status stop_status_;

  // `done` of `total` placed in the phase (as given without one); mutex_ held.
  std::pair<int64_t, int64_t> Placed(int64_t done, int64_t total) const;
  // Stores a report as given.
  void Store(int64_t done, int64_t total, std::string_view message);
};

// A phase of a job's progress for as long as it lives (JobProgress::SetPhase); the phases end
// with it, on every way out of the block.
class PhaseScope {
 public:
  PhaseScope(JobProgress& progress, int64_t base, int64_t width, int64_t total)
      : progress_(progress) {
    progress_.SetPhase(base, width, total);
  }
  ~PhaseScope() { progress_.SetPhase(0, 0, 0); }
  PhaseScope(const PhaseScope&) = delete;
  PhaseScope& operator=(const PhaseScope&) = delete;

 private:
  JobProgress& progress_;
};

// Renews a job's lease every third of it while the runner works, for as long as it lives:
// one posture's registration or one volume's points can take longer than a lease, and a job
// must not look abandoned (and be taken over by another worker) while it runs.
class LeaseKeeper {
 public:
  explicit LeaseKeeper(JobProgress& progress);
  ~LeaseKeeper();
  LeaseKeeper(const LeaseKeeper&) = delete;
  LeaseKeeper& operator=(const LeaseKeeper&) = delete;

 private:
  void Loop();
  JobProgress& progress_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool done_ = false;
  std::thread thread_;  // last: started once the rest is constructed
};

class RegistrationExecutor;

// What a runner is given: the service, the database (this worker's connection), the job as
// claimed, where to report progress, the worker's threads and where registrations run.
struct JobContext {
  SqliteBackend& backend;
  Database& db;
  const Job& job;
  JobProgress& progress;
  ParallelFor& pool;
  RegistrationExecutor& executor;
};

struct JobKindEntry {
  JobKind kind;
  StatusOr<nlohmann::json> (*run)(JobContext& context);
};

// The entry of a stored kind name, or null (a job queued by a newer server, or by hand).
const JobKindEntry* FindJobKind(std::string_view name);

// The runners (one file each).
StatusOr<nlohmann::json> RunIngestJob(JobContext& context);
StatusOr<nlohmann::json> RunRegistrationJob(JobContext& context);
StatusOr<nlohmann::json> RunFitJob(JobContext& context);

}  // namespace handkin
