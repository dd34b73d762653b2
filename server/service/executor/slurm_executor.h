// The `slurm` executor (`handkin serve --executor slurm`): a registration's postures as one
// Slurm array job, one task per posture, each task running this same handkin binary
// (`handkin register --ref-points ... --points ... --out ...`) on a node of the lab's cluster.
//
// The life of a job on Slurm:
//   1. The server writes the job's inputs under SHARED/handkin-<job>/ (the reference's and every
//      posture's bone points, run.sh), records one executor_tasks row per posture
//      (server/store/executor_task_store.h) and submits `sbatch --array`; the array job's id is
//      stored on the rows.
//   2. Each task writes its pose JSON to results/task-<i>.json atomically (a temporary file
//      renamed); the server polls, takes each result into SQLite once (the row turns
//      `ingested`; the pose rows are keyed by posture and bone, so a result seen twice is
//      stored once) and reports progress as tasks finished of tasks.
//   3. A task that failed, timed out or vanished is submitted again (a new array of the failed
//      indices) until it has run max_task_attempts times; then the job fails with
//      `slurm-task-failed` and the tail of that task's stderr.
//   4. DELETE /v1/jobs/{id} reaches scancel. A server that stops (SIGTERM) or dies leaves the
//      tasks running; the next server that claims the job re-attaches to the stored arrays
//      (squeue, then sacct) instead of submitting them again. A job that ends any other way
//      with tasks out (cancelled while queued, failed, out of attempts) has its arrays
//      cancelled by CollectAbandoned, which an idle worker calls.
// The cluster's commands failing for a while (a controller restarting) is waited out for
// lost_after_seconds: no state is believed from a query that failed, and a submission that
// failed is tried again at the next poll.
// The database never leaves the server's local disk: SQLite on a network file system is not
// safe, and only the server writes it. The shared folder holds files only.
#pragma once

#include <memory>
#include <string>

#include "server/service/executor/registration_executor.h"

namespace handkin {

struct SlurmOptions {
  std::string partition;   // sbatch --partition (required)
  std::string shared_dir;  // absolute; the same folder at the same path on the nodes (required)
  std::string account;     // sbatch --account, when not empty
  std::string time_limit = "00:30:00";  // sbatch --time, per task
  int cpus_per_task = 2;                // sbatch --cpus-per-task; the task's threads
  int max_task_attempts = 3;            // runs of one task before the job fails
  double poll_seconds = 2;              // between looks at squeue and the results
  // A task neither known to Slurm nor with a result for this long is lost (and run again).
  double lost_after_seconds = 60;
  double command_timeout_seconds = 60;  // sbatch, squeue, sacct, scancel
  std::string handkin;  // the program the tasks run (absolute); default: this server's binary

  bool IsValid(std::string* why) const;
};

// The executor, once its options are valid ("slurm-options-invalid"), the cluster's commands
// run (sbatch --version; "slurm-unavailable"), the shared folder can be written
// ("shared-dir-unusable") and the binary the tasks run exists (this one unless `handkin` is
// given; resolved now, as a binary replaced while the server runs is no longer at
// /proc/self/exe's path).
StatusOr<std::unique_ptr<RegistrationExecutor>> MakeSlurmExecutor(SlurmOptions options);

}  // namespace handkin
