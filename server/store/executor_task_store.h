// The executor_tasks table (migrations/0005): the tasks of a job that an external executor
// (server/service/executor/slurm_executor.h) runs, one row per array task. A row moves
//   pending -> submitted (-> pending -> submitted again, attempts + 1) -> ingested | stale
// or, when its job ended another way (cancelled while queued, failed), -> abandoned
// and is the server's memory of what it handed to the cluster: a restarted server reads it to
// re-attach to running arrays rather than submit them twice, and `ingested` makes taking a
// task's result into the database happen once however often the result is seen.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/util/status.h"
#include "server/store/database.h"

namespace handkin {

struct ExecutorTask {
  int64_t task = 0;  // the array index
  std::string posture;
  std::string inputs_key;
  std::string bones;                       // the bones its result must pose, "MC2,PP2"
  std::optional<std::string> external_id;  // the array job of the latest submission
  int64_t attempts = 0;
  std::string state = "pending";  // pending, submitted, ingested, stale, abandoned

  bool Finished() const { return state == "ingested" || state == "stale" || state == "abandoned"; }
};

// A job that has ended (succeeded, failed, cancelled) with tasks not finished: its arrays
// may still run on the cluster.
struct AbandonedTasks {
  std::string job;
  std::string job_state;
};

class ExecutorTaskStore {
 public:
  explicit ExecutorTaskStore(Database& db) : db_(db) {}

  // The job's tasks by index; empty when it has none (it was never handed out).
  StatusOr<std::vector<ExecutorTask>> OfJob(const std::string& job);
  // New pending rows (inside the caller's transaction when there is one).
  Status Insert(const std::string& job, const std::vector<ExecutorTask>& tasks, double now);
  // Every update below changes only rows in the state it expects (a pending task submitted, a
  // submitted one pending again, an open one ingested, stale or abandoned), so two runs of one
  // job (a lease that lapsed) cannot undo each other's record.
  //
  // The pending tasks were (re)submitted as array job `external_id`: submitted, attempts + 1.
  Status MarkSubmitted(const std::string& job, const std::vector<int64_t>& tasks,
                       const std::string& external_id, double now);
  // The tasks are about to be submitted again: state pending (attempts and the old array
  // kept), so a server that dies before storing the new array finds it by the job's name.
  Status MarkPending(const std::string& job, const std::vector<int64_t>& tasks, double now);
  // A task's result taken in (ingested) or dropped because its posture changed (stale).
  Status SetState(const std::string& job, int64_t task, const std::string& state, double now);
  // Jobs that ended with tasks still pending or submitted (at most `limit` jobs).
  StatusOr<std::vector<AbandonedTasks>> Abandoned(int limit);
  // Every unfinished task of the job: abandoned.
  Status MarkAbandoned(const std::string& job, double now);

 private:
  Database& db_;
};

}  // namespace handkin
