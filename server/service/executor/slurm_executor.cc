#include "server/service/executor/slurm_executor.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "core/io/json_parse.h"
#include "core/io/pose_json.h"
#include "core/util/clock.h"
#include "core/util/files.h"
#include "server/service/executor/command.h"
#include "server/service/executor/slurm_text.h"
#include "server/service/jobs/job_kind.h"
#include "server/store/executor_task_store.h"
#include "server/store/point_store.h"
#include "server/store/pose_store.h"

namespace handkin {
namespace {

namespace fs = std::filesystem;

constexpr size_t kStderrTailBytes = 2000;

// Paths and names go into run.sh between single quotes: nothing that could end the quoting or
// a line.
bool ShellSafe(const std::string& s) {
  return std::none_of(s.begin(), s.end(), [](unsigned char c) { return c == '\'' || c < 0x20; });
}

bool IsIdentifier(const std::string& s) {
  return !s.empty() && s.size() <= 128 && std::all_of(s.begin(), s.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '-' || c == '_' || c == '.';
  });
}

std::string ThisBinary() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("handkin") : p.string();
}

// A regular file of at most `limit` bytes, read whole; never through a symbolic link, never
// blocking on a FIFO.
StatusOr<std::string> ReadSharedFile(const std::string& path, int64_t limit) {
  const int fd = open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return DataLossError("file-unreadable", std::strerror(errno));
  std::string text;
  struct stat st {};
  bool ok = fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size <= limit;
  if (ok) {
    text.resize(static_cast<size_t>(st.st_size));
    size_t got = 0;
    while (ok && got < text.size()) {
      const ssize_t n = read(fd, text.data() + got, text.size() - got);
      if (n < 0 && errno == EINTR) continue;
      ok = n > 0;
      if (ok) got += static_cast<size_t>(n);
    }
  }
  close(fd);
  if (!ok) return DataLossError("file-unreadable", "not a regular file of a result's size");
  return text;
}

// The last bytes of a file, printable, for a problem a person reads.
std::string TailOf(const std::string& path, size_t bytes) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return "";
  const std::streamoff size = in.tellg();
  const std::streamoff start =
      std::max<std::streamoff>(0, size - static_cast<std::streamoff>(bytes));
  in.seekg(start);
  std::string text(static_cast<size_t>(size - start), '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  for (char& c : text)
    if ((static_cast<unsigned char>(c) < 0x20 && c != '\n') || c == 0x7f) c = ' ';
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

// One registration job on Slurm, from its first submission (or its re-attachment) to its end.
class SlurmRun {
 public:
  SlurmRun(const SlurmOptions& options, JobContext& c, const RegistrationPlan& plan,
           const StorePosturePoses& store)
      : o_(options),
        c_(c),
        plan_(plan),
        store_(store),
        dir_(options.shared_dir + "/handkin-" + c.job.id),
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
  Status Submit(const std::vector<int64_t>& tasks);
  Status AdoptOrSubmitPending();
  StatusOr<TaskStates> QueryStates(bool by_name);
  Status Ingest(ExecutorTask& task);
  Status Poll();
  void CancelAll();
  Status Reload() {
    HANDKIN_ASSIGN_OR_RETURN(tasks_, tasks_db_.OfJob(c_.job.id));
    return Status::Ok();
  }
  void Sleep() const;

  const SlurmOptions& o_;
  JobContext& c_;
  const RegistrationPlan& plan_;
  const StorePosturePoses& store_;
  const std::string dir_;
  ExecutorTaskStore tasks_db_;
  std::vector<ExecutorTask> tasks_;
  std::map<int64_t, double> missing_since_;  // task -> when it was first neither queued nor done
  std::set<int64_t> invalid_;                // tasks whose result was not their poses
  RegistrationCounts counts_;
};

// The inputs of every posture to register, the script, one pending row per task.
Status SlurmRun::Prepare() {
  std::error_code ec;
  fs::create_directories(dir_ + "/results", ec);
  fs::create_directories(dir_ + "/logs", ec);
  if (ec) {
    return FailedPreconditionError("shared-dir-unusable",
                                   fmt::format("cannot make the job's folder: {}", ec.message()));
  }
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
    HANDKIN_ASSIGN_OR_RETURN(const std::vector<BonePoints> points, PointsOf(p, limits, c_.pool));
    HANDKIN_RETURN_IF_ERROR(WritePointSets(fmt::format("{}/task-{}.pts", dir_, i), points));
    ExecutorTask t;
    t.task = static_cast<int64_t>(i);
    t.posture = p.name;
    t.inputs_key = InputsKey(p);
    tasks.push_back(std::move(t));
  }
  tasks_ = tasks;
  HANDKIN_RETURN_IF_ERROR(WriteScript());
  WriteTransaction tx(c_.db);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  HANDKIN_RETURN_IF_ERROR(tasks_db_.Insert(c_.job.id, tasks, WallClock()));
  return tx.Commit();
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
  for (const ExecutorTask& t : tasks_) {
    if (!IsIdentifier(t.posture))
      return InvalidArgumentError("posture-name-invalid", "a posture name cannot go to Slurm");
    script += fmt::format("  {}) posture='{}' ;;\n", t.task, t.posture);
  }
  script += fmt::format(
      "  *) echo \"handkin: this job has no task '${{SLURM_ARRAY_TASK_ID:-}}'\" >&2; exit 2 ;;\n"
      "esac\n"
      "cd '{}'\n"
      "exec '{}' register --ref-points reference.pts --points \"task-$SLURM_ARRAY_TASK_ID.pts\" "
      "--posture \"$posture\" --repeats {} --seed {} --threads \"${{SLURM_CPUS_PER_TASK:-1}}\" "
      "--quiet --out \"results/task-$SLURM_ARRAY_TASK_ID.json\"\n",
      dir_, o_.handkin.empty() ? ThisBinary() : o_.handkin, plan_.options.repeats,
      plan_.options.seed);
  return WriteFileAtomically(dir_ + "/run.sh", script, 0750);
}

Status SlurmRun::Submit(const std::vector<int64_t>& tasks) {
  std::vector<std::string> argv = {"sbatch",
                                   "--parsable",
                                   "--job-name=handkin-" + c_.job.id,
                                   "--array=" + ArraySpec(tasks),
                                   "--partition=" + o_.partition,
                                   "--time=" + o_.time_limit,
                                   fmt::format("--cpus-per-task={}", o_.cpus_per_task),
                                   "--output=" + dir_ + "/logs/task-%a.%A.out",
                                   "--error=" + dir_ + "/logs/task-%a.%A.err",
                                   "--chdir=" + dir_,
                                   "--no-requeue"};
  if (!o_.account.empty()) argv.push_back("--account=" + o_.account);
  argv.push_back(dir_ + "/run.sh");
  CommandOptions run;
  run.timeout_seconds = o_.command_timeout_seconds;
  HANDKIN_ASSIGN_OR_RETURN(const CommandResult r, RunCommand(argv, run));
  // --parsable: "123" or "123;cluster".
  const std::string id = r.out.substr(0, r.out.find_first_not_of("0123456789"));
  if (r.exit_code != 0 || id.empty()) {
    return UnavailableError(
        "slurm-submit-failed",
        fmt::format("sbatch refused the job (exit {}): {}", r.exit_code, r.err.substr(0, 500)));
  }
  spdlog::info("job {}: tasks {} submitted to Slurm as array job {}", c_.job.id, ArraySpec(tasks),
               id);
  WriteTransaction tx(c_.db);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  HANDKIN_RETURN_IF_ERROR(tasks_db_.MarkSubmitted(c_.job.id, tasks, id, WallClock()));
  HANDKIN_RETURN_IF_ERROR(tx.Commit());
  return Reload();
}

// Tasks recorded but not known to be submitted: a server that stopped between sbatch and
// storing its answer finds its array by the job's name; the others are submitted now.
Status SlurmRun::AdoptOrSubmitPending() {
  std::vector<int64_t> pending;
  for (const ExecutorTask& t : tasks_)
    if (t.state == "pending") pending.push_back(t.task);
  if (pending.empty()) return Status::Ok();
  HANDKIN_ASSIGN_OR_RETURN(const TaskStates known, QueryStates(/*by_name=*/true));
  std::map<std::string, std::vector<int64_t>> adopted;
  std::vector<int64_t> submit;
  for (const int64_t task : pending) {
    auto it = std::find_if(known.begin(), known.end(),
                           [&](const auto& kv) { return kv.first.second == task; });
    if (it != known.end()) {
      adopted[it->first.first].push_back(task);
    } else {
      submit.push_back(task);
    }
  }
  for (const auto& [id, list] : adopted) {
    spdlog::info("job {}: re-attached to Slurm array job {}", c_.job.id, id);
    WriteTransaction tx(c_.db);
    HANDKIN_RETURN_IF_ERROR(tx.status());
    HANDKIN_RETURN_IF_ERROR(tasks_db_.MarkSubmitted(c_.job.id, list, id, WallClock()));
    HANDKIN_RETURN_IF_ERROR(tx.Commit());
  }
  if (!submit.empty()) HANDKIN_RETURN_IF_ERROR(Submit(submit));
  return Reload();
}

// What Slurm says of the job's tasks: squeue (jobs the controller still holds, finished ones
// for MinJobAge), then sacct for the arrays squeue no longer knows (when accounting is on).
StatusOr<TaskStates> SlurmRun::QueryStates(bool by_name) {
  CommandOptions run;
  run.timeout_seconds = o_.command_timeout_seconds;
  TaskStates states;
  std::vector<std::string> argv = {"squeue", "--noheader", "--array", "--states=all",
                                   "--format=%F|%K|%T"};
  std::set<std::string> ids;
  if (by_name) {
    argv.push_back("--name=handkin-" + c_.job.id);
  } else {
    for (const ExecutorTask& t : tasks_)
      if (!t.Finished() && t.external_id) ids.insert(*t.external_id);
    if (ids.empty()) return states;
    std::string list;
    for (const std::string& id : ids) list += (list.empty() ? "" : ",") + id;
    argv.push_back("--jobs=" + list);
  }
  HANDKIN_ASSIGN_OR_RETURN(const CommandResult q, RunCommand(argv, run));
  // squeue fails for a list of ids it has all forgotten ("Invalid job id"): sacct may know.
  if (q.exit_code == 0) ParseSqueueStates(q.out, states);
  std::string unknown;
  for (const std::string& id : ids) {
    const bool seen = std::any_of(states.begin(), states.end(),
                                  [&](const auto& kv) { return kv.first.first == id; });
    if (!seen) unknown += (unknown.empty() ? "" : ",") + id;
  }
  if (!unknown.empty()) {
    const StatusOr<CommandResult> a =
        RunCommand({"sacct", "--noheader", "--parsable2", "--allocations", "--jobs=" + unknown,
                    "--format=JobID,State"},
                   run);
    if (a.ok() && a->exit_code == 0) ParseSacctStates(a->out, states);
  }
  if (q.exit_code != 0 && by_name) {
    return UnavailableError("slurm-query-failed", fmt::format("squeue failed (exit {}): {}",
                                                              q.exit_code, q.err.substr(0, 500)));
  }
  return states;
}

// Takes task's result into the database once. A result that is not the pose JSON of its
// posture is removed and the task counts as failed (it runs again).
Status SlurmRun::Ingest(ExecutorTask& task) {
  const std::string path = ResultPath(task.task);
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(path, ec))) return NotFoundError("result-missing", "none yet");
  auto bad = [&](const std::string& why) {
    fs::remove(path, ec);
    return DataLossError("slurm-result-invalid",
                         fmt::format("task {} ({}) wrote a result that is not its poses: {}",
                                     task.task, task.posture, why));
  };
  // Anybody with the shared folder could have put something there: only a regular file, not
  // followed through a link, no larger than a result can be.
  const StatusOr<std::string> text = ReadSharedFile(path, kMaxTaskResultBytes);
  if (!text.ok()) return bad(text.status().message());
  const StatusOr<std::vector<PoseRow>> poses = TaskResultPoses(*text, task.posture);
  if (!poses.ok()) return bad(poses.status().message());
  // The posture as stored now: if its files (or the reference's) changed since the task was
  // submitted, the result describes what is gone.
  const auto current = std::find_if(plan_.stored.begin(), plan_.stored.end(), [&](const auto* p) {
    return p->name == task.posture && InputsKey(*p) == task.inputs_key;
  });
  bool stored = false;
  if (current != plan_.stored.end()) {
    HANDKIN_ASSIGN_OR_RETURN(stored, store_(**current, *poses));
  }
  task.state = stored ? "ingested" : "stale";
  if (stored) {
    ++counts_.postures;
    counts_.poses += static_cast<int64_t>(poses->size());
  } else {
    ++counts_.stale;
  }
  return tasks_db_.SetState(c_.job.id, task.task, task.state, WallClock());
}

// One look: results taken in, failed and lost tasks submitted again (or the job failed).
Status SlurmRun::Poll() {
  for (ExecutorTask& t : tasks_) {
    if (t.Finished()) continue;
    if (Status s = Ingest(t); !s.ok() && s.reason() != "result-missing") {
      if (s.reason() != "slurm-result-invalid") return s;
      spdlog::warn("job {}: {}", c_.job.id, s.message());
      invalid_.insert(t.task);  // run it again now
    }
  }
  if (std::all_of(tasks_.begin(), tasks_.end(), [](const auto& t) { return t.Finished(); }))
    return Status::Ok();
  HANDKIN_ASSIGN_OR_RETURN(const TaskStates states, QueryStates(/*by_name=*/false));
  const double now = WallClock();
  std::vector<int64_t> again;
  for (const ExecutorTask& t : tasks_) {
    if (t.Finished() || !t.external_id) continue;
    const auto it = states.find({*t.external_id, t.task});
    const std::string state = it == states.end() ? "" : it->second;
    bool failed = invalid_.count(t.task) > 0 || IsFailedState(state);
    if (!failed && (state.empty() || state == "COMPLETED")) {
      // Gone from the queue (or done) without a result: a shared folder that is slow to show
      // the file, or a task lost with its node. Given time, then run again.
      const double since = missing_since_.try_emplace(t.task, now).first->second;
      failed = now - since > o_.lost_after_seconds;
    } else if (!failed) {
      missing_since_.erase(t.task);
    }
    if (!failed) continue;
    // A last look: the result may have arrived since.
    if (fs::exists(ResultPath(t.task))) continue;
    if (t.attempts >= o_.max_task_attempts) {
      const std::string tail = TailOf(StderrPath(t), kStderrTailBytes);
      CancelAll();
      std::string detail =
          fmt::format("the Slurm task of posture {} failed {} times (last: array job {}, {}){}",
                      t.posture, t.attempts, *t.external_id, state.empty() ? "lost" : state,
                      tail.empty() ? "" : "; its stderr ends: " + tail);
      // The shared folder is the server's business; the owner learns what the task said.
      for (size_t at; (at = detail.find(o_.shared_dir)) != std::string::npos;)
        detail.replace(at, o_.shared_dir.size(), "the shared folder");
      return Status(StatusCode::kAborted, "slurm-task-failed", detail);
    }
    spdlog::warn("job {}: task {} ({}) {} in array job {}: submitting it again", c_.job.id, t.task,
                 t.posture, state.empty() ? "lost" : state, *t.external_id);
    again.push_back(t.task);
  }
  for (const int64_t task : again) {
    missing_since_.erase(task);
    invalid_.erase(task);
  }
  if (!again.empty()) HANDKIN_RETURN_IF_ERROR(Submit(again));
  return Status::Ok();
}

void SlurmRun::CancelAll() {
  std::set<std::string> ids;
  for (const ExecutorTask& t : tasks_)
    if (!t.Finished() && t.external_id) ids.insert(*t.external_id);
  CommandOptions run;
  run.timeout_seconds = o_.command_timeout_seconds;
  for (const std::string& id : ids) {
    const StatusOr<CommandResult> r = RunCommand({"scancel", id}, run);
    if (!r.ok() || r->exit_code != 0) spdlog::warn("job {}: scancel {} failed", c_.job.id, id);
  }
}

void SlurmRun::Sleep() const {
  const auto until =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(o_.poll_seconds);
  while (std::chrono::steady_clock::now() < until && !c_.progress.IsCancelled())
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
}

StatusOr<RegistrationCounts> SlurmRun::Run() {
  if (!IsIdentifier(c_.job.id))
    return InvalidArgumentError("job-params-invalid", "a job id that cannot name a folder");
  HANDKIN_RETURN_IF_ERROR(Reload());
  if (tasks_.empty()) {
    if (plan_.todo.empty()) return counts_;
    HANDKIN_RETURN_IF_ERROR(Prepare());
    HANDKIN_RETURN_IF_ERROR(Reload());
  } else {
    spdlog::info("job {}: re-attaching to its {} Slurm tasks", c_.job.id, tasks_.size());
  }
  HANDKIN_RETURN_IF_ERROR(AdoptOrSubmitPending());
  const int64_t total = static_cast<int64_t>(tasks_.size());
  while (true) {
    if (c_.progress.IsCancelled()) {
      // The owner's cancel reaches the cluster; a stopping server or a lost lease leaves the
      // tasks running for the server that takes the job next.
      if (c_.progress.CancelRequested()) {
        CancelAll();
        std::error_code ec;
        fs::remove_all(dir_, ec);
      }
      return CancelledError("registration stopped");
    }
    HANDKIN_RETURN_IF_ERROR(Poll());
    const int64_t finished =
        std::count_if(tasks_.begin(), tasks_.end(), [](const auto& t) { return t.Finished(); });
    if (finished == total) break;
    std::set<std::string> arrays;
    for (const ExecutorTask& t : tasks_)
      if (!t.Finished() && t.external_id) arrays.insert(*t.external_id);
    std::string names;
    for (const std::string& a : arrays) names += (names.empty() ? "" : ", ") + a;
    c_.progress.Report(finished + 1, total + 1,
                       fmt::format("{} of {} postures registered on Slurm (array job {})", finished,
                                   total, names));
    Sleep();
  }
  // Counted over every task: a re-attached run took in only the rest.
  counts_ = {};
  for (const ExecutorTask& t : tasks_) {
    if (t.state == "stale") {
      ++counts_.stale;
      continue;
    }
    ++counts_.postures;
    HANDKIN_ASSIGN_OR_RETURN(const int64_t poses,
                             PoseStore(c_.db).CountInPosture(*c_.job.hand_id, t.posture));
    counts_.poses += poses;
  }
  std::error_code ec;
  fs::remove_all(dir_, ec);
  return counts_;
}

class SlurmExecutor : public RegistrationExecutor {
 public:
  explicit SlurmExecutor(SlurmOptions options) : options_(std::move(options)) {}
  std::string_view name() const override { return "slurm"; }
  StatusOr<RegistrationCounts> Register(JobContext& c, const RegistrationPlan& plan,
                                        const StorePosturePoses& store) override {
    SlurmRun run(options_, c, plan, store);
    return run.Run();
  }

 private:
  SlurmOptions options_;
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
  if (time_limit.empty() || time_limit.find_first_not_of("0123456789:-") != std::string::npos)
    return fail("--slurm-time: Slurm's [D-]HH:MM:SS");
  if (cpus_per_task < 1 || cpus_per_task > 1024) return fail("--slurm-cpus-per-task: 1 to 1024");
  if (max_task_attempts < 1 || max_task_attempts > 100)
    return fail("--slurm-max-attempts: 1 to 100");
  if (!(poll_seconds >= 0.05 && poll_seconds <= 3600)) return fail("poll interval: 0.05 to 3600 s");
  if (!(lost_after_seconds >= 0 && command_timeout_seconds > 0))
    return fail("timeouts must be positive");
  return true;
}

Status CheckSlurmReady(const SlurmOptions& options) {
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
  return Status::Ok();
}

std::unique_ptr<RegistrationExecutor> MakeSlurmExecutor(SlurmOptions options) {
  return std::make_unique<SlurmExecutor>(std::move(options));
}

}  // namespace handkin
