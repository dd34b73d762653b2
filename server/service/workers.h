// The workers that run the service's jobs: each claims a job from the queue (JobStore), finds
// its kind's runner (server/service/jobs/job_kind.h), runs it with a thread pool of its own,
// reports progress (which renews its lease) and records the result. The loop knows no kind:
// the runners own what a job does, and make it idempotent.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "server/service/sqlite_backend.h"
#include "server/store/job_store.h"

namespace handkin {

class RegistrationExecutor;

struct WorkerOptions {
  // Jobs at once; 0: one per core. Each job's parallel work uses threads_per_worker threads
  // (0: all cores), so a lone registration has the whole machine and several jobs share it.
  int workers = 0;
  int threads_per_worker = 0;
  double lease_seconds = 30;  // renewed with every progress report
  double idle_poll_seconds = 0.2;
  // Where registrations run (server/service/executor/); null: this process's threads. Not
  // owned: it outlives the workers.
  RegistrationExecutor* executor = nullptr;
};

class WorkerPool {
 public:
  WorkerPool(SqliteBackend& backend, WorkerOptions options);
  ~WorkerPool();  // Stop()

  void Start();
  // Stops claiming, tells running jobs to stop, hands them back to the queue (their attempt
  // not counted) and waits for the threads.
  void Stop();

 private:
  void Loop(int index);
  SqliteBackend& backend_;
  WorkerOptions options_;
  std::atomic<bool> stopping_{false};
  std::vector<std::thread> threads_;
};

// Runs one claimed job to its end (succeeded, failed or cancelled), or releases it when
// `stopping` becomes true. Exposed for tests.
void RunJob(SqliteBackend& backend, const Job& job, const std::string& worker,
            const WorkerOptions& options, const std::atomic<bool>& stopping);

}  // namespace handkin
