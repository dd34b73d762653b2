#include "server/service/workers.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <mutex>

#include "api/problem.h"
#include "core/io/json_parse.h"
#include "core/util/thread_pool.h"
#include "server/service/executor/registration_executor.h"
#include "server/service/jobs/job_kind.h"

namespace handkin {

void RunJob(SqliteBackend& backend, const Job& job, const std::string& worker,
            const WorkerOptions& options, const std::atomic<bool>& stopping) {
  auto db = backend.Db();
  if (!db.ok()) {
    spdlog::error("worker {}: {}", worker, db.status().ToString());
    return;  // the lease runs out and another worker takes the job
  }
  JobStore jobs(**db);
  JobProgress progress(backend, job, worker, options.lease_seconds, stopping);
  ThreadPool pool(options.threads_per_worker);
  // A job's failure is the job's: an exception or a refused allocation fails it with a
  // problem, and the worker goes on to the next.
  StatusOr<nlohmann::json> result = InternalError("the job did not run");
  try {
    if (const JobKindEntry* kind = FindJobKind(job.kind)) {
      static const std::unique_ptr<RegistrationExecutor> local = MakeLocalExecutor();
      RegistrationExecutor& executor = options.executor ? *options.executor : *local;
      JobContext context{backend, **db, job, progress, pool, executor};
      const LeaseKeeper keeper(progress);
      result = kind->run(context);
    } else {
      result = InvalidArgumentError("job-kind-unknown",
                                    fmt::format("no worker runs jobs of kind '{}'", job.kind));
    }
  } catch (const std::bad_alloc&) {
    result = ResourceExhaustedError("job-out-of-memory",
                                    "the job needed more memory than the server could give");
  } catch (const std::exception& e) {
    spdlog::error("worker {}: job {}: {}", worker, job.id, e.what());
    result = InternalError(fmt::format("the job stopped on an unexpected error: {}", e.what()));
  }
  // A result the runner finished is the job's, even if a cancel arrived after the work was
  // done (a fit's model is stored by then); a cancel or a stop the runner obeyed ends it
  // cancelled or handed back; a lost lease leaves it to the worker that has it now.
  const Status& stop = progress.stop_status();
  Status recorded;
  if (stop.reason() == "job-lease-lost") {
    return;
  } else if (result.ok()) {
    recorded = jobs.Succeed(job.id, worker, DumpJson(*result));
  } else if (stopping) {
    recorded = jobs.Release(job.id, worker);
  } else if (stop.code() == StatusCode::kCancelled) {
    recorded = jobs.AcknowledgeCancel(job.id, worker);
  } else {
    // Why the job stopped: the runner's error, or what stopped it (a database failure).
    // Shown to the job's owner: the files it names are the posture's, not paths of the server.
    const Status why = WithMessageReplaced(stop.ok() ? result.status() : stop, backend.data_dir(),
                                           "the data directory");
    recorded = jobs.Fail(job.id, worker, DumpJson(api::ProblemJson(why)));
  }
  if (!recorded.ok()) spdlog::warn("worker {}: job {}: {}", worker, job.id, recorded.ToString());
}

WorkerPool::WorkerPool(SqliteBackend& backend, WorkerOptions options)
    : backend_(backend), options_(options) {
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (options_.workers < 1) options_.workers = cores;
  if (options_.threads_per_worker < 1) options_.threads_per_worker = cores;
}

WorkerPool::~WorkerPool() {
  Stop();
}

void WorkerPool::Start() {
  for (int i = 0; i < options_.workers; ++i) threads_.emplace_back([this, i] { Loop(i); });
}

void WorkerPool::Stop() {
  stopping_ = true;
  for (std::thread& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
}

void WorkerPool::Loop(int index) {
  const std::string worker = fmt::format("{}-w{}", NewId().substr(0, 8), index);
  std::chrono::steady_clock::time_point last_collection{};
  while (!stopping_) {
    auto db = backend_.Db();
    StatusOr<std::optional<Job>> job = db.ok()
                                           ? JobStore(**db).Claim(worker, options_.lease_seconds)
                                           : StatusOr<std::optional<Job>>(db.status());
    if (!job.ok()) spdlog::warn("worker {}: {}", worker, job.status().ToString());
    if (job.ok() && job->has_value()) {
      try {
        RunJob(backend_, **job, worker, options_, stopping_);
      } catch (const std::exception& e) {  // recording the outcome failed: the lease runs out
        spdlog::error("worker {}: {}", worker, e.what());
      }
      continue;
    }
    // Idle: files replaced or deleted while jobs ran are collected now (at most every 2 s).
    const auto now = std::chrono::steady_clock::now();
    if (now - last_collection > std::chrono::seconds(2)) {
      last_collection = now;
      if (index == 0) {
        if (Status s = backend_.CollectGarbage(); !s.ok())
          spdlog::warn("worker {}: collecting files: {}", worker, s.ToString());
      }
      // Any idle worker (a Slurm job holds its worker for hours): one at a time.
      if (options_.executor && db.ok()) {
        if (Status s = options_.executor->CollectAbandoned(**db); !s.ok())
          spdlog::warn("worker {}: collecting abandoned tasks: {}", worker, s.ToString());
      }
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(options_.idle_poll_seconds));
  }
}

}  // namespace handkin
