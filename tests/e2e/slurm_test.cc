// Registration on a real Slurm (issue 16): a one-node cluster started for this suite
// (scripts/slurm-local.sh: Debian's slurmctld and slurmd 22.05 with munge, everything under a
// temporary folder), `handkin serve --executor slurm` on loopback, every request over HTTP.
// What a client sees must be what the local executor gives; what the cluster sees is checked
// with squeue and the server's own rows (executor_tasks).
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "server/store/database.h"
#include "server/store/executor_task_store.h"
#include "tests/support/server_process.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

using testing::HttpResult;
using testing::ServerProcess;

// Runs a shell command; its standard output.
std::string Shell(const std::string& command, int* exit_code = nullptr) {
  std::string out;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return out;
  char buffer[4096];
  while (size_t n = fread(buffer, 1, sizeof buffer, pipe)) out.append(buffer, n);
  const int status = pclose(pipe);
  if (exit_code) *exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

class Slurm : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    suite_ = new testing::TempDir;
    const auto r = testing::RunHandkin(
        "phantom --quiet --postures 4 --voxel 0.5 --seed 2 --bones MC3,PP3,PM3,PD3 --out " +
        suite_->File("h"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    int exit_code = -1;
    const std::string started = Shell(fmt::format("{}/scripts/slurm-local.sh start {} 2>&1",
                                                  HANDKIN_SOURCE_DIR, suite_->File("cluster")),
                                      &exit_code);
    ASSERT_EQ(exit_code, 0) << started;
    // The server and the commands below find the cluster through SLURM_CONF.
    setenv("SLURM_CONF", suite_->File("cluster/slurm.conf").c_str(), 1);
  }
  static void TearDownTestSuite() {
    Shell(fmt::format("{}/scripts/slurm-local.sh stop {}", HANDKIN_SOURCE_DIR,
                      suite_->File("cluster")));
    delete suite_;
  }

  void SetUp() override {
    ASSERT_NE(suite_, nullptr);
    data_ = dir_.File("data");
    shared_ = dir_.File("shared");
    std::filesystem::create_directories(shared_);
    alice_ = testing::AddUser(data_, "alice");
  }
  void TearDown() override {
    server_.reset();
    if (!blocker_.empty()) Shell("scancel " + blocker_);
  }

  std::string SlurmArgs(const std::string& more = "") const {
    return fmt::format(
        "--lease-seconds 2 --executor slurm --slurm-partition debug --shared-dir {} "
        "--slurm-cpus-per-task 1 --slurm-poll-seconds 0.3 {}",
        shared_, more);
  }
  void StartServer(const std::string& more = "") {
    server_ = std::make_unique<ServerProcess>(data_, SlurmArgs(more));
  }

  // A hand with the phantom's five postures (labels and image) uploaded.
  std::string HandWithPostures(const ServerProcess& server) {
    return HandWithPostures(server, alice_);
  }
  std::string HandWithPostures(const ServerProcess& server, const std::string& token) {
    const HttpResult r = server.Request("POST", "/v1/hands", token,
                                        R"({"name": "phantom", "reference_posture": "p00"})");
    EXPECT_EQ(r.status, 201) << r.body;
    const std::string hand = r.Json()["id"].get<std::string>();
    for (const char* p : {"p00", "p01", "p02", "p03", "p04"}) {
      for (const char* kind : {"labels", "image"}) {
        const HttpResult u =
            server.Upload("/v1/hands/" + hand + "/postures/" + p + "/" + kind, token,
                          suite_->File(fmt::format("h/{}_{}.nii.gz", p, kind)));
        EXPECT_EQ(u.status, 200) << p << " " << kind << ": " << u.body;
      }
    }
    return hand;
  }
  std::string Register(const ServerProcess& server, const std::string& hand) {
    return Register(server, hand, alice_);
  }
  std::string Register(const ServerProcess& server, const std::string& hand,
                       const std::string& token) {
    const HttpResult r = server.Request("POST", "/v1/hands/" + hand + "/registrations", token,
                                        R"({"repeats": 60, "seed": 7})");
    EXPECT_EQ(r.status, 202) << r.body;
    return r.Json().value("id", "");
  }
  nlohmann::json Wait(const std::string& job, double seconds = 240) {
    return testing::WaitForJob(*server_, alice_, job, seconds);
  }
  std::vector<ExecutorTask> Tasks(const std::string& job) const {
    auto db = Database::Open(data_ + "/handkin.db");
    if (!db.ok()) return {};
    auto tasks = ExecutorTaskStore(**db).OfJob(job);
    return tasks.ok() ? *tasks : std::vector<ExecutorTask>{};
  }
  // The array tasks squeue still lists as pending or running for the handkin job. A squeue
  // that fails is asked again (an empty answer from a failed call is not an empty queue);
  // one that keeps failing answers "squeue failed", which no caller takes for empty.
  std::string Queued(const std::string& job) const {
    for (int attempt = 0; attempt < 20; ++attempt) {
      int exit_code = -1;
      const std::string out =
          Shell("squeue --noheader --array --states=PENDING,RUNNING --name=handkin-" + job +
                    " --format=%i",
                &exit_code);
      if (exit_code == 0) return out;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    return "squeue failed";
  }
  // Waits until the job's tasks are submitted: the array is known to squeue and its id is in
  // every task's row. squeue can list the array before the server has stored what sbatch
  // answered, so squeue alone does not say that the rows name it.
  bool WaitSubmitted(const std::string& job) const {
    for (int i = 0; i < 300; ++i) {
      const std::vector<ExecutorTask> tasks = Tasks(job);
      const bool stored =
          !tasks.empty() && std::all_of(tasks.begin(), tasks.end(), [](const ExecutorTask& t) {
            return t.external_id.has_value();
          });
      if (stored && !Queued(job).empty()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }
  // A server, a hand, and its registration submitted while the node is taken (Block()): its
  // array waits in squeue until Unblock(). {hand, job}.
  std::pair<std::string, std::string> RegistrationWaitingOnTheCluster() {
    StartServer();
    const std::string hand = HandWithPostures(*server_);
    EXPECT_TRUE(Block()) << "the blocking job did not start: the tasks may run at once";
    const std::string job = Register(*server_, hand);
    EXPECT_TRUE(WaitSubmitted(job));
    return {hand, job};
  }
  // Takes every core of the node, so the next arrays stay pending until Unblock(). Whether
  // the blocking job runs.
  bool Block() {
    blocker_ =
        Shell(fmt::format("sbatch --parsable --cpus-per-task={} --output=/dev/null "
                          "--wrap 'sleep 600'",
                          sysconf(_SC_NPROCESSORS_ONLN)));
    while (!blocker_.empty() && (blocker_.back() == '\n')) blocker_.pop_back();
    if (blocker_.empty()) return false;
    for (int i = 0; i < 100; ++i) {
      if (Shell("squeue --noheader --states=RUNNING --jobs=" + blocker_ + " --format=%i")
              .find(blocker_) != std::string::npos)
        return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }
  void Unblock() {
    Shell("scancel " + blocker_);
    blocker_.clear();
  }
  nlohmann::json Poses(const ServerProcess& server, const std::string& hand) const {
    return Poses(server, hand, alice_);
  }
  static nlohmann::json Poses(const ServerProcess& server, const std::string& hand,
                              const std::string& token) {
    return server.Request("GET", "/v1/hands/" + hand + "/poses", token).Json()["poses"];
  }

  static testing::TempDir* suite_;
  testing::TempDir dir_;
  std::string data_, shared_, alice_, blocker_;
  std::unique_ptr<ServerProcess> server_;
};

testing::TempDir* Slurm::suite_ = nullptr;

TEST_F(Slurm, RegistersAsTheLocalExecutorDoesThenFitsAndDownloads) {
  StartServer();
  const std::string hand = HandWithPostures(*server_);
  const std::string job = Register(*server_, hand);
  const nlohmann::json done = Wait(job);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["result"]["postures"], 4);
  EXPECT_EQ(done["result"]["poses"], 16);
  EXPECT_EQ(done["progress"]["done"], done["progress"]["total"]);
  // One array job, one task per posture, each run once and taken in once.
  const std::vector<ExecutorTask> tasks = Tasks(job);
  ASSERT_EQ(tasks.size(), 4u);
  for (const ExecutorTask& t : tasks) {
    EXPECT_EQ(t.state, "ingested") << t.posture;
    EXPECT_EQ(t.attempts, 1) << t.posture;
    EXPECT_EQ(t.external_id, tasks[0].external_id);
  }
  // The job's folder on the shared file system is gone once its results are in.
  EXPECT_FALSE(std::filesystem::exists(shared_ + "/handkin-" + job));

  // The same uploads through the local executor: the same poses, byte for byte.
  testing::TempDir local_dir;
  const std::string local_data = local_dir.File("data");
  const std::string local_token = testing::AddUser(local_data, "alice");
  {
    const ServerProcess local(local_data, "--lease-seconds 5");
    const std::string local_hand = HandWithPostures(local, local_token);
    const std::string local_job = Register(local, local_hand, local_token);
    const nlohmann::json local_done = testing::WaitForJob(local, local_token, local_job, 240);
    ASSERT_EQ(local_done["state"], "succeeded") << local_done.dump();
    const nlohmann::json local_poses = Poses(local, local_hand, local_token);
    const nlohmann::json slurm_poses = Poses(*server_, hand);
    ASSERT_EQ(slurm_poses.size(), 16u);
    ASSERT_EQ(local_poses.size(), 16u);
    for (size_t i = 0; i < slurm_poses.size(); ++i)
      EXPECT_EQ(slurm_poses[i].dump(), local_poses[i].dump()) << i;
  }

  // Fit and download, as after a local registration.
  const HttpResult fit =
      server_->Request("POST", "/v1/hands/" + hand + "/models", alice_,
                       R"({"preset": "intermediate", "bootstrap_resamples": 0})");
  ASSERT_EQ(fit.status, 202) << fit.body;
  const nlohmann::json fitted = Wait(fit.Json()["id"].get<std::string>());
  ASSERT_EQ(fitted["state"], "succeeded") << fitted.dump();
  const std::string model = fitted["result"]["model"].get<std::string>();
  const HttpResult osim = server_->Request("GET", "/v1/models/" + model + "/osim", alice_);
  EXPECT_EQ(osim.status, 200) << osim.body;
  EXPECT_EQ(osim.body.substr(0, 2), "PK");
}

TEST_F(Slurm, AKilledServerReattachesAndStoresEachPoseOnce) {
  const auto [hand, job] = RegistrationWaitingOnTheCluster();
  const std::vector<ExecutorTask> before = Tasks(job);
  ASSERT_EQ(before.size(), 4u);
  ASSERT_TRUE(before[0].external_id.has_value());
  // The server dies while its tasks wait; they run and finish while no server is up.
  server_->Kill();
  Unblock();
  for (int i = 0; i < 600 && !Queued(job).empty(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_TRUE(Queued(job).empty());
  // The next server claims the job when its lease runs out, finds the array by its id, and
  // takes the results in; nothing is submitted again.
  StartServer();
  const nlohmann::json done = Wait(job);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["attempts"], 2);
  EXPECT_EQ(done["result"]["poses"], 16);
  const std::vector<ExecutorTask> after = Tasks(job);
  EXPECT_EQ(after.size(), 4u);
  for (const ExecutorTask& t : after) {
    EXPECT_EQ(t.state, "ingested") << t.posture;
    EXPECT_EQ(t.attempts, 1) << t.posture;
    EXPECT_EQ(t.external_id, before[0].external_id) << t.posture;
  }
  const nlohmann::json poses = Poses(*server_, hand);
  EXPECT_EQ(poses.size(), 16u);  // 4 postures x 4 bones, none twice
  server_->Terminate();
  auto db = Database::Open(data_ + "/handkin.db").value();
  EXPECT_EQ(db->IntegrityCheck().value(), "ok");
}

TEST_F(Slurm, ASigtermLeavesTheTasksRunningForTheNextServer) {
  const auto [hand, job] = RegistrationWaitingOnTheCluster();
  EXPECT_EQ(server_->Terminate(), 0);
  EXPECT_FALSE(Queued(job).empty());  // a stopping server cancels nothing on the cluster
  Unblock();
  StartServer();
  const nlohmann::json done = Wait(job);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  const std::vector<ExecutorTask> tasks = Tasks(job);
  EXPECT_EQ(tasks.size(), 4u);
  for (const ExecutorTask& t : tasks) EXPECT_EQ(t.attempts, 1) << t.posture;
  EXPECT_EQ(Poses(*server_, hand).size(), 16u);
}

TEST_F(Slurm, CancellingAJobCancelsItsArray) {
  const auto [hand, job] = RegistrationWaitingOnTheCluster();
  // Held (JobHeldAdmin: root holds it here), as an administrator or a limit would keep it:
  // the job's progress says why it waits.
  const std::vector<ExecutorTask> tasks = Tasks(job);
  ASSERT_FALSE(tasks.empty());
  ASSERT_TRUE(tasks[0].external_id.has_value());
  const std::string array = *tasks[0].external_id;
  Shell("scontrol hold " + array);
  std::string message;
  for (int i = 0; i < 100 && message.find("pending: JobHeld") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    message = server_->Request("GET", "/v1/jobs/" + job, alice_).Json()["progress"]["message"];
  }
  EXPECT_NE(message.find("4 pending: JobHeld"), std::string::npos) << message;
  const HttpResult cancel = server_->Request("DELETE", "/v1/jobs/" + job, alice_);
  EXPECT_EQ(cancel.status, 200) << cancel.body;
  EXPECT_EQ(cancel.Json()["cancel_requested"], true);
  const nlohmann::json done = Wait(job);
  EXPECT_EQ(done["state"], "cancelled") << done.dump();
  bool gone = false;
  for (int i = 0; i < 100 && !gone; ++i) {
    gone = Queued(job).empty();
    if (!gone) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(gone) << Queued(job);
  EXPECT_TRUE(Poses(*server_, hand).empty());
  EXPECT_FALSE(std::filesystem::exists(shared_ + "/handkin-" + job));
}

// A wrapper in place of handkin on the nodes: fails the tasks named in control files (once,
// always, or after the real handkin wrote the result), and runs the real handkin otherwise.
std::string FailingWrapper(const testing::TempDir& dir) {
  const std::string path = dir.File("flaky-handkin.sh");
  testing::WriteFile(
      path, fmt::format("#!/bin/sh\n"
                        "control={0}\n"
                        "task=$SLURM_ARRAY_TASK_ID\n"
                        "if [ -e \"$control/always-$task\" ]; then\n"
                        "  echo \"simulated node failure in task $task\" >&2; exit 3\n"
                        "fi\n"
                        "if [ -e \"$control/once-$task\" ]; then\n"
                        "  rm -f \"$control/once-$task\"\n"
                        "  echo \"simulated failure, first attempt\" >&2; exit 4\n"
                        "fi\n"
                        "if [ -e \"$control/link-$task\" ]; then\n"
                        "  ln -s {0}/secret \"results/task-$task.json\"; exit 0\n"
                        "fi\n"
                        "if [ -e \"$control/after-$task\" ]; then\n"
                        "  {1} \"$@\"; echo \"failed after writing its result\" >&2; exit 5\n"
                        "fi\n"
                        "exec {1} \"$@\"\n",
                        dir.File("control"), HANDKIN_BINARY));
  std::filesystem::permissions(path, std::filesystem::perms::owner_all);
  std::filesystem::create_directories(dir.File("control"));
  return path;
}

TEST_F(Slurm, AFailedTaskRunsAgainAndFailsTheJobWhenItKeepsFailing) {
  const std::string wrapper = FailingWrapper(dir_);
  StartServer("--slurm-max-attempts 2 --slurm-handkin " + wrapper);
  // Task 1 fails once: submitted again on its own, and the job succeeds. Task 3 fails after
  // its result is written: the result is taken in once, and the task not run again.
  testing::WriteFile(dir_.File("control/once-1"), "");
  testing::WriteFile(dir_.File("control/after-3"), "");
  const std::string hand = HandWithPostures(*server_);
  const std::string job = Register(*server_, hand);
  const nlohmann::json done = Wait(job);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  const std::vector<ExecutorTask> tasks = Tasks(job);
  ASSERT_EQ(tasks.size(), 4u);
  EXPECT_EQ(tasks[1].attempts, 2);
  EXPECT_NE(tasks[1].external_id, tasks[0].external_id);  // a new array of the failed task
  EXPECT_EQ(tasks[0].attempts, 1);
  EXPECT_EQ(tasks[3].attempts, 1);
  EXPECT_EQ(tasks[3].state, "ingested");
  EXPECT_EQ(Poses(*server_, hand).size(), 16u);
  std::filesystem::remove(dir_.File("control/after-3"));

  // Task 2 fails every time: after two runs the job fails with what the task said.
  testing::WriteFile(dir_.File("control/always-2"), "");
  const std::string hand2 = HandWithPostures(*server_);
  const std::string job2 = Register(*server_, hand2);
  const nlohmann::json failed = Wait(job2);
  ASSERT_EQ(failed["state"], "failed") << failed.dump();
  const nlohmann::json& error = failed["error"];
  EXPECT_EQ(error["reason"], "slurm-task-failed") << error.dump();
  EXPECT_EQ(error["status"], 409);
  const std::string detail = error["detail"].get<std::string>();
  EXPECT_NE(detail.find("simulated node failure in task 2"), std::string::npos) << detail;
  EXPECT_NE(detail.find("failed 2 times"), std::string::npos) << detail;
  EXPECT_EQ(detail.find(shared_), std::string::npos) << detail;  // no server path
  EXPECT_TRUE(Queued(job2).empty());
  std::filesystem::remove(dir_.File("control/always-2"));

  // Task 0 leaves a link to a file it should not show in place of its result: not read, run
  // again, and the job fails without a byte of that file in its problem.
  testing::WriteFile(dir_.File("control/secret"), "root:x:0:0:secret");
  testing::WriteFile(dir_.File("control/link-0"), "");
  const std::string hand3 = HandWithPostures(*server_);
  const std::string job3 = Register(*server_, hand3);
  const nlohmann::json linked = Wait(job3);
  ASSERT_EQ(linked["state"], "failed") << linked.dump();
  EXPECT_EQ(linked["error"]["reason"], "slurm-task-failed");
  EXPECT_EQ(linked.dump().find("secret"), std::string::npos) << linked.dump();
  // A failed job's folder keeps the tasks' logs for the administrator, not the bone points.
  const std::string folder = shared_ + "/handkin-" + job3;
  EXPECT_TRUE(std::filesystem::exists(folder + "/logs"));
  EXPECT_TRUE(std::filesystem::exists(folder + "/run.sh"));
  EXPECT_FALSE(std::filesystem::exists(folder + "/reference.pts"));
  EXPECT_FALSE(std::filesystem::exists(folder + "/task-0.pts"));
}

TEST_F(Slurm, TasksOfAJobCancelledWhileNoServerRanAreCancelledByTheNext) {
  const auto [hand, job] = RegistrationWaitingOnTheCluster();
  EXPECT_EQ(server_->Terminate(), 0);  // the job handed back: queued, its array still pending
  // Cancelled while queued: at once, in the database, with no worker to tell the cluster.
  {
    auto db = Database::Open(data_ + "/handkin.db").value();
    ASSERT_TRUE(
        db->Exec("UPDATE jobs SET state = 'cancelled', finished_at = 1 WHERE id = '" + job + "'")
            .ok());
  }
  ASSERT_FALSE(Queued(job).empty());
  StartServer();  // its idle worker finds the array of an ended job and cancels it
  bool gone = false;
  for (int i = 0; i < 150 && !gone; ++i) {
    gone = Queued(job).empty();
    if (!gone) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(gone) << Queued(job);
  const auto abandoned = [&] {
    const std::vector<ExecutorTask> tasks = Tasks(job);
    return !tasks.empty() && tasks[0].state == "abandoned";
  };
  for (int i = 0; i < 50 && !abandoned(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const std::vector<ExecutorTask> tasks = Tasks(job);
  EXPECT_EQ(tasks.size(), 4u);
  for (const ExecutorTask& t : tasks) EXPECT_EQ(t.state, "abandoned") << t.posture;
  EXPECT_FALSE(std::filesystem::exists(shared_ + "/handkin-" + job));
}

// Fake sbatch and squeue in front of the real ones on the server's PATH: each fails as its
// control file says (`sbatch-fail-N`: the next N calls fail; `sbatch-taken-N`: the next N are
// taken by Slurm but answer as failed, as an sbatch that timed out; `squeue-fail-N`).
std::string FlakyClusterCommands(const testing::TempDir& dir) {
  const std::string bin = dir.File("flaky-bin");
  std::filesystem::create_directories(bin);
  // take KIND: uses up one call of the first control file COMMAND-KIND-N (N calls left).
  const std::string script = R"sh(#!/bin/sh
control=CONTROL
real=$(PATH=/usr/bin:/bin command -v COMMAND)
take() {
  for f in "$control"/COMMAND-$1-*; do
    [ -e "$f" ] || continue
    n=${f##*-}
    rm -f "$f"
    if [ "$n" -gt 1 ]; then : > "${f%-*}-$((n - 1))"; fi
    return 0
  done
  return 1
}
if take fail; then echo "COMMAND: simulated controller outage" >&2; exit 1; fi
if take taken; then "$real" "$@" >/dev/null; echo "COMMAND: timed out" >&2; exit 1; fi
exec "$real" "$@"
)sh";
  for (const std::string command : {"sbatch", "squeue"}) {
    std::string text = script;
    for (size_t at; (at = text.find("CONTROL")) != std::string::npos;)
      text.replace(at, 7, dir.File("control"));
    for (size_t at; (at = text.find("COMMAND")) != std::string::npos;) text.replace(at, 7, command);
    testing::WriteFile(bin + "/" + command, text);
    std::filesystem::permissions(bin + "/" + command, std::filesystem::perms::owner_all);
  }
  std::filesystem::create_directories(dir.File("control"));
  return bin;
}

TEST_F(Slurm, AControllerThatDoesNotAnswerForAWhileIsWaitedOut) {
  const std::string bin = FlakyClusterCommands(dir_);
  const char* env_path = std::getenv("PATH");
  const std::string path = env_path ? env_path : "/usr/bin:/bin";
  setenv("PATH", (bin + ":" + path).c_str(), 1);
  StartServer("--slurm-lost-after-seconds 30");
  setenv("PATH", path.c_str(), 1);
  const std::string hand = HandWithPostures(*server_);

  // The first sbatch is taken but answers as failed (a timeout): the next poll finds the array
  // by the job's name instead of submitting the tasks again. squeue then fails three times.
  testing::WriteFile(dir_.File("control/sbatch-taken-1"), "");
  testing::WriteFile(dir_.File("control/squeue-fail-3"), "");
  const std::string job = Register(*server_, hand);
  const nlohmann::json done = Wait(job);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  const std::vector<ExecutorTask> tasks = Tasks(job);
  ASSERT_EQ(tasks.size(), 4u);
  // Each task ran once, in the one array that ever ran for the job: adopted when squeue
  // answered again, or - if its tasks finished first - taken in from their results while
  // their rows still waited (attempts 0: the server never saw the submission succeed).
  for (const ExecutorTask& t : tasks) {
    EXPECT_EQ(t.state, "ingested") << t.posture;
    EXPECT_LE(t.attempts, 1) << t.posture;
  }
  const std::string arrays =
      Shell("squeue --noheader --states=all --name=handkin-" + job + " --format=%F | sort -u");
  EXPECT_EQ(std::count(arrays.begin(), arrays.end(), '\n'), 1)
      << arrays << testing::ReadFile(data_ + ".serve.out");
  EXPECT_EQ(Poses(*server_, hand).size(), 16u);

  // sbatch refuses twice in a row (a controller restarting): tried again at the next polls.
  testing::WriteFile(dir_.File("control/sbatch-fail-2"), "");
  const std::string hand2 = HandWithPostures(*server_);
  const nlohmann::json again = Wait(Register(*server_, hand2));
  ASSERT_EQ(again["state"], "succeeded") << again.dump();
  EXPECT_EQ(Poses(*server_, hand2).size(), 16u);
}

TEST_F(Slurm, WrongFlagsAreRefusedAtStart) {
  for (const std::string& args :
       {fmt::format("--executor slurm --shared-dir {}", shared_),  // no partition
        std::string("--executor slurm --slurm-partition debug"),   // no shared folder
        fmt::format("--executor slurm --slurm-partition debug --shared-dir {}/missing", shared_),
        fmt::format("--executor slurm --slurm-partition 'a b' --shared-dir {}", shared_),
        fmt::format("--executor slurm --slurm-partition debug --shared-dir {} --slurm-time x",
                    shared_)}) {
    const auto r =
        testing::RunHandkin(fmt::format("serve --listen 127.0.0.1:0 --data {} {}", data_, args));
    EXPECT_NE(r.exit_code, 0) << args;
    const bool named =
        r.err.find("slurm") != std::string::npos || r.err.find("shared-dir") != std::string::npos;
    EXPECT_TRUE(named) << args << ": " << r.err;
  }
}

}  // namespace
}  // namespace handkin
