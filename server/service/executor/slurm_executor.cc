#include "server/service/executor/slurm_executor.h"

#include <fmt/format.h>
#include <pwd.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <regex>
#include <set>
#include <thread>

#include "core/util/clock.h"
#include "core/util/files.h"
#include "server/service/executor/command.h"
#include "server/service/executor/shared_folder.h"
#include "server/service/executor/slurm_text.h"
#include "server/service/jobs/job_kind.h"
#include "server/store/executor_task_store.h"
#include "server/store/point_store.h"
#include "server/store/pose_store.h"

namespace handkin {
namespace {

namespace fs = std::filesystem;

constexpr int64_t kStderrTailBytes = 2000;

// Paths go into run.sh between single quotes: nothing that could end the quoting or a line.
bool ShellSafe(const std::string& s) {
  return std::none_of(s.begin(), s.end(), [](unsigned char c) { return c == '\'' || c < 0x20; });
}

bool IsIdentifier(const std::string& s) {
  return !s.empty() && s.size() <= 128 && std::all_of(s.begin(), s.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '-' || c == '_' || c == '.';
  });
}

std::string JoinedIds(const std::set<std::string>& ids, const char* separator = ",") {
  std::string out;
  for (const std::string& id : ids) out += (out.empty() ? "" : separator) + id;
  return out;
}

// Lines of text a person reads in a problem: the shared folder's path is the server's
// business (and the administrator's), not the job owner's.
std::string WithoutFolder(std::string text, const std::string& folder) {
  for (size_t at; !folder.empty() && (at = text.find(folder)) != std::string::npos;)
    text.replace(at, folder.size(), "the shared folder");
  return text;
}

StatusOr<CommandResult> RunClusterCommand(const SlurmOptions& o,
                                          const std::vector<std::string>& argv) {
  CommandOptions run;
  run.timeout_seconds = o.command_timeout_seconds;
  return RunCommand(argv, run);
}

// The Slurm job name of every array of a handkin job (what adoption and scancel find them
// by), and the job's folder in the shared folder.
std::string SlurmJobName(const std::string& job) {
  return "handkin-" + job;
}
std::string JobFolder(const SlurmOptions& o, const std::string& job) {
  return o.shared_dir + "/" + SlurmJobName(job);
}

// This account's name, as scancel --user wants it.
std::string UserName() {
  const passwd* pw = getpwuid(geteuid());
  return pw && pw->pw_name ? pw->pw_name : std::to_string(geteuid());
}

// Cancels every array of the handkin job this account has - by the job's name, so also an
// array whose id was never stored (an sbatch that timed out but was taken, a server that died
// before storing the id). Whether Slurm took the cancel.
bool ScancelJob(const SlurmOptions& o, const std::string& job) {
  const StatusOr<CommandResult> r =
      RunClusterCommand(o, {"scancel", "--name=" + SlurmJobName(job), "--user=" + UserName()});
  if (r.ok() && r->exit_code == 0) return true;
  spdlog::warn("job {}: scancel failed: {}", job,
               r.ok() ? r->err.substr(0, 300) : r.status().ToString());
  return false;
}

// Seconds on a clock that does not jump (the timers of lost tasks and failing commands).
double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The folder of a finished job: removed; of a failed one, only its inputs (patients' bone
// points), so that run.sh and the tasks' logs stay for the administrator. Only a folder of
// this account that nobody else may write (MakePrivateFolder's): never into somebody else's.
void RemoveJobFolder(const std::string& dir, bool keep_logs) {
  if (!IsPrivateFolder(dir)) return;
  std::error_code ec;
  if (!keep_logs) {
    fs::remove_all(dir, ec);
    return;
  }
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == ".pts") fs::remove(it->path(), ec);
  }
}

// One registration job on Slurm, from its first submission (or its re-attachment) to its end.
class SlurmRun {
 public:
  SlurmRun(const SlurmOptions& options, JobContext& c, const RegistrationPlan& plan,
           const StorePosturePoses& store, std::function<void(Database&)> collect)
      : o_(options),
        c_(c),
        plan_(plan),
        store_(store),
        collect_(std::move(collect)),
        dir_(JobFolder(options, c.job.id)),
        tasks_db_(c.db) {}

  StatusOr<RegistrationCounts> Run();

 private:
  std::string InputsKey(const PostureFiles& p) const {
    return plan_.reference->points + "|" + p.points;
  }
  std::string ResultPath(int64_t task) const {
    return fmt::format("{}/results/task-{}.json", dir_, task);
  }
  std::string StderrPath(const ExecutorTask& t) const {
    return fmt::format("{}/logs/task-{}.{}.err", dir_, t.task, t.external_id.value_or("0"));
  }
  Status Prepare();
  Status WriteScript() const;
  Status SubmitPending();
  StatusOr<std::optional<TaskStates>> QueryStates(bool by_name);
  Status Ingest(ExecutorTask& task);
  Status IngestResults();
  Status Step();
  Status Reload();
  std::set<std::string> Arrays() const;
  RegistrationCounts Counts();
  void Sleep() const;
  std::string WaitingFor() const;

  const SlurmOptions& o_;
  JobContext& c_;
  const RegistrationPlan& plan_;
  const StorePosturePoses& store_;
  std::function<void(Database&)> collect_;  // other jobs' abandoned arrays, now and then
  double last_collection_ = 0;
  const std::string dir_;
  ExecutorTaskStore tasks_db_;
  std::vector<ExecutorTask> tasks_;
  std::map<int64_t, double> missing_since_;  // task -> when it was first neither queued nor done
  std::set<int64_t> invalid_;                // tasks whose result was not their poses
  TaskStates waiting_;                       // why tasks are pending, as squeue last said
  std::optional<double> submit_failing_since_;
  // Whether pending tasks may already run in an array whose id was never stored (a server
  // that died between sbatch and storing its answer, an sbatch that timed out): they are
  // looked for by the job's name before they are submitted.
  bool adopt_ = false;
  std::optional<double> query_failing_since_;
};

Status SlurmRun::Reload() {
  HANDKIN_ASSIGN_OR_RETURN(tasks_, tasks_db_.OfJob(c_.job.id));
  return Status::Ok();
}

// The arrays that may still run tasks of the job.
std::set<std::string> SlurmRun::Arrays() const {
  std::set<std::string> ids;
  for (const ExecutorTask& t : tasks_)
    if (!t.Finished() && t.external_id) ids.insert(*t.external_id);
  return ids;
}

// The job's folder (private to the server's account), the inputs of every posture, the
// script, one pending row per task.
Status SlurmRun::Prepare() {
  for (const std::string& folder : {dir_, dir_ + "/results", dir_ + "/logs"})
    HANDKIN_RETURN_IF_ERROR(MakePrivateFolder(folder));
  const VolumeLimits limits = c_.backend.UploadLimits();
  c_.progress.Report(0, static_cast<int64_t>(plan_.todo.size()) + 1,
                     "writing the inputs of the Slurm tasks");
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<BonePoints> ref,
                           PointsOf(*plan_.reference, limits, c_.pool));
  HANDKIN_RETURN_IF_ERROR(WritePointSets(dir_ + "/reference.pts", ref));
  std::vector<ExecutorTask> tasks;
  for (size_t i = 0; i < plan_.todo.size(); ++i) {
    if (c_.progress.IsCancelled()) return CancelledError("registration stopped");
    const PostureFiles& p = *plan_.todo[i];
    if (!IsIdentifier(p.name))
      return InvalidArgumentError("posture-name-invalid", "a posture name cannot go to Slurm");
    HANDKIN_ASSIGN_OR_RETURN(const std::vector<BonePoints> points, PointsOf(p, limits, c_.pool));
    HANDKIN_RETURN_IF_ERROR(WritePointSets(fmt::format("{}/task-{}.pts", dir_, i), points));
    ExecutorTask t;
    t.task = static_cast<int64_t>(i);
    t.posture = p.name;
    t.inputs_key = InputsKey(p);
    // Registration answers every bone in both point sets (RegisterPostures), and only those.
    for (const BonePoints& r : ref) {
      const bool both = std::any_of(points.begin(), points.end(),
                                    [&](const BonePoints& b) { return b.bone == r.bone; });
      if (both) t.bones += (t.bones.empty() ? "" : ",") + std::string(NameOf(r.bone));
    }
    tasks.push_back(std::move(t));
  }
  tasks_ = tasks;
  HANDKIN_RETURN_IF_ERROR(WriteScript());
  WriteTransaction tx(c_.db);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  HANDKIN_RETURN_IF_ERROR(tasks_db_.Insert(c_.job.id, tasks, WallClock()));
  HANDKIN_RETURN_IF_ERROR(tx.Commit());
  return Reload();
}

// run.sh: task i registers task-i.pts against reference.pts, as `handkin register` does on
// the command line, and writes results/task-i.json (the pose JSON) atomically.
Status SlurmRun::WriteScript() const {
  std::string script = fmt::format(
      "#!/bin/sh\n"
      "# Written by handkin serve for registration job {}: one array task per posture.\n"
      "set -eu\n"
      "case \"${{SLURM_ARRAY_TASK_ID:-}}\" in\n",
      c_.job.id);
  for (const ExecutorTask& t : tasks_)
    script += fmt::format("  {}) posture='{}' ;;\n", t.task, t.posture);
  script += fmt::format(
      "  *) echo \"handkin: this job has no task '${{SLURM_ARRAY_TASK_ID:-}}'\" >&2; exit 2 ;;\n"
      "esac\n"
      "cd '{}'\n"
      "exec '{}' register --ref-points reference.pts --points \"task-$SLURM_ARRAY_TASK_ID.pts\" "
      "--posture \"$posture\" --repeats {} --seed {} --threads \"${{SLURM_CPUS_PER_TASK:-1}}\" "
      "--quiet --out \"results/task-$SLURM_ARRAY_TASK_ID.json\"\n",
      dir_, o_.handkin, plan_.options.repeats, plan_.options.seed);
  return WriteFileAtomically(dir_ + "/run.sh", script, 0700);
}

// Submits the pending tasks as one array. With adopt_, a pending task that an array of this
// job already runs is taken as submitted to it instead. A failed sbatch is tried again at the
// next poll, for lost_after_seconds.
Status SlurmRun::SubmitPending() {
  std::vector<int64_t> pending;
  for (const ExecutorTask& t : tasks_)
    if (t.state == "pending") pending.push_back(t.task);
  if (pending.empty()) {
    adopt_ = false;
    submit_failing_since_.reset();
    return Status::Ok();
  }
  if (adopt_) {
    HANDKIN_ASSIGN_OR_RETURN(const std::optional<TaskStates> known, QueryStates(/*by_name=*/true));
    if (!known) return Status::Ok();  // no answer: try again at the next poll
    adopt_ = false;
    std::map<std::string, std::vector<int64_t>> adopted;
    std::vector<int64_t> rest;
    for (const int64_t task : pending) {
      const ExecutorTask& t = *std::find_if(tasks_.begin(), tasks_.end(),
                                            [&](const ExecutorTask& x) { return x.task == task; });
      // The newest array that runs the task (pending or running: not done, not failed), and
      // not the one it was last in.
      std::optional<std::string> newest;
      for (const auto& [key, state] : *known) {
        const bool active = IsActiveState(state) && state != "COMPLETING";
        if (key.second != task || !active || key.first == t.external_id.value_or("")) continue;
        if (!newest || key.first.size() > newest->size() ||
            (key.first.size() == newest->size() && key.first > *newest))
          newest = key.first;  // ids are decimal numbers: longer is newer
      }
      if (newest) {
        adopted[*newest].push_back(task);
      } else {
        rest.push_back(task);
      }
    }
    for (const auto& [id, list] : adopted) {
      spdlog::info("job {}: re-attached to Slurm array job {}", c_.job.id, id);
      WriteTransaction tx(c_.db);
      HANDKIN_RETURN_IF_ERROR(tx.status());
      HANDKIN_RETURN_IF_ERROR(tasks_db_.MarkSubmitted(c_.job.id, list, id, WallClock()));
      HANDKIN_RETURN_IF_ERROR(tx.Commit());
    }
    HANDKIN_RETURN_IF_ERROR(Reload());  // what was adopted is counted once, and only once
    pending = rest;
    if (pending.empty()) {
      submit_failing_since_.reset();
      return Status::Ok();
    }
  }
  std::vector<std::string> argv = {"sbatch",
                                   "--parsable",
                                   "--job-name=" + SlurmJobName(c_.job.id),
                                   "--array=" + ArraySpec(pending),
                                   "--partition=" + o_.partition,
                                   "--time=" + o_.time_limit,
                                   fmt::format("--cpus-per-task={}", o_.cpus_per_task),
                                   "--output=" + dir_ + "/logs/task-%a.%A.out",
                                   "--error=" + dir_ + "/logs/task-%a.%A.err",
                                   "--chdir=" + dir_,
                                   "--no-requeue"};
  if (!o_.account.empty()) argv.push_back("--account=" + o_.account);
  argv.push_back(dir_ + "/run.sh");
  const StatusOr<CommandResult> r = RunClusterCommand(o_, argv);
  // --parsable: "123" or "123;cluster".
  std::string id;
  if (r.ok() && r->exit_code == 0) id = r->out.substr(0, r->out.find_first_not_of("0123456789"));
  if (id.empty()) {
    const std::string why = r.ok() ? fmt::format("sbatch refused the tasks (exit {}): {}",
                                                 r->exit_code, r->err.substr(0, 500))
                                   : r.status().message();
    const double now = SteadySeconds();
    if (!submit_failing_since_) submit_failing_since_ = now;
    adopt_ = true;  // a timed-out sbatch may have been taken all the same
    spdlog::warn("job {}: {}", c_.job.id, why);
    if (now - *submit_failing_since_ < o_.lost_after_seconds) return Status::Ok();
    return Status(StatusCode::kAborted, "slurm-submit-failed",
                  WithoutFolder("Slurm did not take the registration's tasks: " + why, dir_));
  }
  submit_failing_since_.reset();
  spdlog::info("job {}: tasks {} submitted to Slurm as array job {}", c_.job.id, ArraySpec(pending),
               id);
  WriteTransaction tx(c_.db);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  HANDKIN_RETURN_IF_ERROR(tasks_db_.MarkSubmitted(c_.job.id, pending, id, WallClock()));
  HANDKIN_RETURN_IF_ERROR(tx.Commit());
  return Reload();
}

// What Slurm says of the job's tasks - squeue (jobs the controller still holds, finished
// ones for MinJobAge), then sacct for the arrays squeue no longer knows - or nullopt when it
// could not be asked (no state is believed from a failed query). By name: every array of the
// job this account runs, whatever its id.
StatusOr<std::optional<TaskStates>> SlurmRun::QueryStates(bool by_name) {
  TaskStates states;
  if (!by_name) waiting_.clear();
  std::vector<std::string> argv = {"squeue",       "--noheader", "--array",
                                   "--states=all", "--me",       "--format=%F|%K|%T|%r"};
  const std::set<std::string> ids = by_name ? std::set<std::string>{} : Arrays();
  if (by_name) {
    argv.push_back("--name=" + SlurmJobName(c_.job.id));
  } else {
    if (ids.empty()) return std::optional<TaskStates>(states);
    argv.push_back("--jobs=" + JoinedIds(ids));
  }
  const StatusOr<CommandResult> q = RunClusterCommand(o_, argv);
  const bool squeue_ok = q.ok() && q->exit_code == 0;
  if (squeue_ok) ParseSqueueStates(q->out, states, by_name ? nullptr : &waiting_);
  // squeue fails for a list of ids it has all forgotten ("Invalid job id"): sacct may know.
  std::set<std::string> unknown;
  for (const std::string& id : ids) {
    const bool seen = std::any_of(states.begin(), states.end(),
                                  [&](const auto& kv) { return kv.first.first == id; });
    if (!seen) unknown.insert(id);
  }
  // sacct answers only for the arrays it was asked about: with none, it says nothing.
  bool sacct_ok = false;
  if (!unknown.empty()) {
    const StatusOr<CommandResult> a =
        RunClusterCommand(o_, {"sacct", "--noheader", "--parsable2", "--allocations",
                               "--jobs=" + JoinedIds(unknown), "--format=JobID,State"});
    sacct_ok = a.ok() && a->exit_code == 0;
    if (sacct_ok) ParseSacctStates(a->out, states);
  }
  // "Invalid job id" from squeue with sacct off (no accounting) is an answer: those arrays
  // are gone. A controller that does not answer, or a timeout, is not.
  const bool forgotten = q.ok() && !squeue_ok && q->err.find("Invalid job id") != std::string::npos;
  if (squeue_ok || sacct_ok || forgotten) {
    query_failing_since_.reset();
    return std::optional<TaskStates>(states);
  }
  const double now = SteadySeconds();
  if (!query_failing_since_) query_failing_since_ = now;
  const std::string why = q.ok() ? q->err.substr(0, 300) : q.status().message();
  spdlog::warn("job {}: squeue failed: {}", c_.job.id, why);
  if (now - *query_failing_since_ > o_.lost_after_seconds) {
    return Status(
        StatusCode::kAborted, "slurm-unavailable",
        WithoutFolder("Slurm did not answer about the registration's tasks: " + why, dir_));
  }
  return std::optional<TaskStates>();
}

// Takes a task's result into the database once: its poses and its row's `ingested` in one
// transaction. A result that is not the pose JSON of its posture's bones is removed and the
// task run again.
Status SlurmRun::Ingest(ExecutorTask& task) {
  const std::string path = ResultPath(task.task);
  const StatusOr<std::string> text = ReadOwnFile(path, kMaxTaskResultBytes);
  if (!text.ok() && text.status().reason() == "file-missing") return text.status();
  StatusOr<std::vector<PoseRow>> poses =
      text.ok() ? TaskResultPoses(*text, task.posture, task.bones) : text.status();
  if (!poses.ok()) {
    std::error_code ec;
    fs::remove_all(path, ec);
    return DataLossError("slurm-result-invalid",
                         fmt::format("task {} ({}) left a result that is not its poses: {}",
                                     task.task, task.posture, poses.status().message()));
  }
  // The posture as stored now: if its files (or the reference's) changed since the task was
  // submitted, the result describes what is gone.
  const auto current = std::find_if(plan_.stored.begin(), plan_.stored.end(), [&](const auto* p) {
    return p->name == task.posture && InputsKey(*p) == task.inputs_key;
  });
  const double now = WallClock();
  bool stored = false;
  if (current != plan_.stored.end()) {
    HANDKIN_ASSIGN_OR_RETURN(stored, store_(**current, *poses, [&] {
                               return tasks_db_.SetState(c_.job.id, task.task, "ingested", now);
                             }));
  }
  if (!stored) HANDKIN_RETURN_IF_ERROR(tasks_db_.SetState(c_.job.id, task.task, "stale", now));
  task.state = stored ? "ingested" : "stale";
  return Status::Ok();
}

Status SlurmRun::IngestResults() {
  for (ExecutorTask& t : tasks_) {
    if (t.Finished()) continue;
    const Status s = Ingest(t);
    if (s.ok() || s.reason() == "file-missing") continue;
    if (s.reason() != "slurm-result-invalid") return s;
    spdlog::warn("job {}: {}", c_.job.id, s.message());
    invalid_.insert(t.task);
  }
  return Status::Ok();
}

// One look: results taken in, states asked, failed and lost tasks submitted again (or the
// job failed), pending ones submitted.
Status SlurmRun::Step() {
  HANDKIN_RETURN_IF_ERROR(IngestResults());
  HANDKIN_RETURN_IF_ERROR(SubmitPending());
  if (std::all_of(tasks_.begin(), tasks_.end(), [](const auto& t) { return t.Finished(); }))
    return Status::Ok();
  HANDKIN_ASSIGN_OR_RETURN(const std::optional<TaskStates> states, QueryStates(/*by_name=*/false));
  if (!states) return Status::Ok();  // Slurm did not answer: nothing is concluded
  const double now = SteadySeconds();
  std::vector<int64_t> again;
  for (const ExecutorTask& t : tasks_) {
    if (t.Finished() || t.state != "submitted" || !t.external_id) continue;
    const auto it = states->find({*t.external_id, t.task});
    const std::string state = it == states->end() ? "" : it->second;
    const bool active = IsActiveState(state);
    bool failed = IsFailedState(state) || (invalid_.count(t.task) > 0 && !active);
    if (!failed && !active) {
      // Gone from the queue (or done) without a result: a shared folder that is slow to show
      // the file, or a task lost with its node. Given time, then run again.
      const double since = missing_since_.try_emplace(t.task, now).first->second;
      failed = now - since > o_.lost_after_seconds;
    } else if (active) {
      missing_since_.erase(t.task);
    }
    if (!failed) continue;
    // Arrived since: taken in next time (unless it is the invalid one that could not go).
    if (!invalid_.count(t.task) && IsRegularFile(ResultPath(t.task))) continue;
    if (t.attempts >= o_.max_task_attempts) {
      const std::string tail = TailOfOwnFile(StderrPath(t), kStderrTailBytes);
      return Status(
          StatusCode::kAborted, "slurm-task-failed",
          WithoutFolder(
              fmt::format("the Slurm task of posture {} failed {} times (last: array "
                          "job {}, {}){}",
                          t.posture, t.attempts, *t.external_id, state.empty() ? "lost" : state,
                          tail.empty() ? "" : "; its stderr ends: " + tail),
              o_.shared_dir));
    }
    spdlog::warn("job {}: task {} ({}) {} in array job {}: submitting it again", c_.job.id, t.task,
                 t.posture, state.empty() ? "lost" : state, *t.external_id);
    again.push_back(t.task);
  }
  if (again.empty()) return Status::Ok();
  for (const int64_t task : again) {
    missing_since_.erase(task);
    invalid_.erase(task);
  }
  // Pending first, in the database: a server that dies before the new array's id is stored
  // finds that array by the job's name instead of submitting the tasks a third time.
  WriteTransaction tx(c_.db);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  HANDKIN_RETURN_IF_ERROR(tasks_db_.MarkPending(c_.job.id, again, WallClock()));
  HANDKIN_RETURN_IF_ERROR(tx.Commit());
  HANDKIN_RETURN_IF_ERROR(Reload());
  return SubmitPending();
}

// "; 3 pending: QOSMaxJobsPerUserLimit" when squeue last said open tasks wait for a reason
// other than their turn: a task that cannot start (a time limit above the partition's, an
// account's limit) shows in the job's progress instead of the job just running on.
std::string SlurmRun::WaitingFor() const {
  std::map<std::string, int> reasons;
  for (const ExecutorTask& t : tasks_) {
    if (t.Finished() || !t.external_id) continue;
    const auto it = waiting_.find({*t.external_id, t.task});
    if (it != waiting_.end() && it->second != "None" && it->second != "Priority" &&
        it->second != "Resources")
      ++reasons[it->second];
  }
  std::string out;
  for (const auto& [reason, n] : reasons) out += fmt::format("; {} pending: {}", n, reason);
  return out;
}

void SlurmRun::Sleep() const {
  const auto until =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(o_.poll_seconds);
  while (std::chrono::steady_clock::now() < until && !c_.progress.IsCancelled())
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
}

// Counted over every task: a re-attached run took in only the rest.
RegistrationCounts SlurmRun::Counts() {
  RegistrationCounts counts;
  for (const ExecutorTask& t : tasks_) {
    if (t.state == "stale") {
      ++counts.stale;
      continue;
    }
    if (t.state != "ingested") continue;
    ++counts.postures;
    const StatusOr<int64_t> poses = PoseStore(c_.db).CountInPosture(*c_.job.hand_id, t.posture);
    if (poses.ok()) counts.poses += *poses;
  }
  return counts;
}

StatusOr<RegistrationCounts> SlurmRun::Run() {
  if (!IsIdentifier(c_.job.id))
    return InvalidArgumentError("job-params-invalid", "a job id that cannot name a folder");
  HANDKIN_RETURN_IF_ERROR(Reload());
  const bool reattached = !tasks_.empty();
  if (!reattached) {
    if (plan_.todo.empty()) return RegistrationCounts{};
    if (Status s = Prepare(); !s.ok()) {
      RemoveJobFolder(dir_, /*keep_logs=*/false);  // only if it is the server's own
      return s;
    }
  } else {
    spdlog::info("job {}: re-attaching to its {} Slurm tasks", c_.job.id, tasks_.size());
  }
  // Results that arrived while no server watched are taken in before anything is submitted.
  adopt_ = reattached;
  Status status = IngestResults();
  if (status.ok()) status = SubmitPending();
  const int64_t total = static_cast<int64_t>(tasks_.size());
  while (status.ok()) {
    if (c_.progress.IsCancelled()) {
      // The owner's cancel reaches the cluster; a stopping server or a lost lease leaves the
      // tasks running for the server that takes the job next.
      if (!c_.progress.CancelRequested()) return CancelledError("registration handed back");
      // The rows stay open: once the job is recorded cancelled, CollectAbandoned marks them
      // (and cancels again what a failed scancel left running).
      ScancelJob(o_, c_.job.id);
      RemoveJobFolder(dir_, /*keep_logs=*/false);
      return CancelledError("registration cancelled");
    }
    status = Step();
    if (!status.ok()) break;
    const int64_t finished =
        std::count_if(tasks_.begin(), tasks_.end(), [](const auto& t) { return t.Finished(); });
    if (finished == total) {
      // A task run twice (lost, then found) may have a second array still queued.
      if (std::any_of(tasks_.begin(), tasks_.end(), [](const auto& t) { return t.attempts > 1; }))
        ScancelJob(o_, c_.job.id);
      RemoveJobFolder(dir_, /*keep_logs=*/false);
      return Counts();
    }
    c_.progress.Report(finished + 1, total + 1,
                       fmt::format("{} of {} postures registered on Slurm (array job {}){}",
                                   finished, total, JoinedIds(Arrays(), ", "), WaitingFor()));
    if (collect_ && SteadySeconds() - last_collection_ > 10) {
      last_collection_ = SteadySeconds();
      collect_(c_.db);
    }
    Sleep();
  }
  // The job fails: whatever of it still runs on the cluster is cancelled, the inputs go, the
  // logs stay. The rows stay open (a server stopping now hands the job back, and the next run
  // resubmits what this one cancelled); CollectAbandoned closes them once it is recorded.
  ScancelJob(o_, c_.job.id);
  RemoveJobFolder(dir_, /*keep_logs=*/true);
  return status;
}

class SlurmExecutor : public RegistrationExecutor {
 public:
  explicit SlurmExecutor(SlurmOptions options) : options_(std::move(options)) {}
  std::string_view name() const override { return "slurm"; }
  StatusOr<RegistrationCounts> Register(JobContext& c, const RegistrationPlan& plan,
                                        const StorePosturePoses& store) override {
    SlurmRun run(options_, c, plan, store, [this](Database& db) {
      if (Status s = CollectAbandoned(db); !s.ok()) spdlog::warn("{}", s.ToString());
    });
    return run.Run();
  }

  // Jobs that ended while their tasks were out - cancelled while queued (after a server
  // handed them back), failed or out of attempts at a claim - have their arrays cancelled
  // and their folders removed (a failed job's logs kept).
  // Called by every idle worker and by running Slurm jobs; one at a time, a few jobs a call
  // (each a scancel that may wait for a slow controller). A job whose scancel failed stays
  // open and is tried again next time.
  Status CollectAbandoned(Database& db) override {
    const std::unique_lock lock(collecting_, std::try_to_lock);
    if (!lock.owns_lock()) return Status::Ok();
    try {
      ExecutorTaskStore tasks(db);
      HANDKIN_ASSIGN_OR_RETURN(const std::vector<AbandonedTasks> abandoned, tasks.Abandoned(5));
      for (const AbandonedTasks& a : abandoned) {
        if (!IsIdentifier(a.job)) continue;
        spdlog::info("job {} ended ({}) with Slurm tasks out: cancelling them", a.job, a.job_state);
        if (!ScancelJob(options_, a.job)) continue;
        RemoveJobFolder(JobFolder(options_, a.job), a.job_state == "failed");
        HANDKIN_RETURN_IF_ERROR(tasks.MarkAbandoned(a.job, WallClock()));
      }
      return Status::Ok();
    } catch (const std::exception& e) {
      return InternalError(fmt::format("collecting abandoned Slurm tasks: {}", e.what()));
    }
  }

 private:
  SlurmOptions options_;
  std::mutex collecting_;
};

}  // namespace

bool SlurmOptions::IsValid(std::string* why) const {
  auto fail = [&](std::string text) {
    if (why) *why = std::move(text);
    return false;
  };
  if (partition.empty() || !IsIdentifier(partition))
    return fail("--slurm-partition: a partition name (letters, digits, '-', '_', '.')");
  if (!account.empty() && !IsIdentifier(account))
    return fail("--slurm-account: an account name (letters, digits, '-', '_', '.')");
  if (shared_dir.empty() || shared_dir.front() != '/' || !ShellSafe(shared_dir))
    return fail("--shared-dir: an absolute path without quotes or control characters");
  if (!handkin.empty() && (handkin.front() != '/' || !ShellSafe(handkin)))
    return fail("--slurm-handkin: an absolute path without quotes or control characters");
  // Slurm's forms: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS.
  static const std::regex time_form(R"(^(\d{1,5}-)?\d{1,5}(:\d{1,2}){0,2}$)");
  if (!std::regex_match(time_limit, time_form))
    return fail("--slurm-time: Slurm's [D-]HH:MM:SS (or MM, MM:SS, D-HH)");
  if (cpus_per_task < 1 || cpus_per_task > 1024) return fail("--slurm-cpus-per-task: 1 to 1024");
  if (max_task_attempts < 1 || max_task_attempts > 100)
    return fail("--slurm-max-attempts: 1 to 100");
  if (!(poll_seconds >= 0.05 && poll_seconds <= 3600))
    return fail("--slurm-poll-seconds: 0.05 to 3600");
  if (!(lost_after_seconds >= poll_seconds && lost_after_seconds <= 86400))
    return fail("--slurm-lost-after-seconds: from --slurm-poll-seconds to 86400");
  if (!(command_timeout_seconds > 0 && command_timeout_seconds <= 3600))
    return fail("the cluster commands' timeout: up to 3600 s");
  return true;
}

StatusOr<std::unique_ptr<RegistrationExecutor>> MakeSlurmExecutor(SlurmOptions options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgumentError("slurm-options-invalid", why);
  const StatusOr<CommandResult> v = RunCommand({"sbatch", "--version"});
  if (!v.ok() || v->exit_code != 0) {
    return FailedPreconditionError(
        "slurm-unavailable",
        "--executor slurm needs sbatch, squeue, sacct and scancel on the server's PATH");
  }
  std::error_code ec;
  if (!fs::is_directory(options.shared_dir, ec) ||
      access(options.shared_dir.c_str(), W_OK | X_OK) != 0) {
    return FailedPreconditionError(
        "shared-dir-unusable",
        fmt::format("--shared-dir {} is not a folder this server can write", options.shared_dir));
  }
  if (options.handkin.empty()) options.handkin = fs::read_symlink("/proc/self/exe", ec).string();
  if (ec || !ShellSafe(options.handkin) || access(options.handkin.c_str(), X_OK) != 0) {
    return FailedPreconditionError(
        "slurm-options-invalid",
        fmt::format("the tasks' handkin binary '{}' cannot be run; give --slurm-handkin",
                    options.handkin));
  }
  return std::unique_ptr<RegistrationExecutor>(std::make_unique<SlurmExecutor>(std::move(options)));
}

}  // namespace handkin
