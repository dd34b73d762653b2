// `handkin serve`: the HTTP service - API, store, workers - until SIGTERM or SIGINT.
// `handkin user add NAME [--admin]`: a new user and its bearer token.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <csignal>
#include <cstdio>

#include "api/routes/route_table.h"
#include "server/cli/cli_util.h"
#include "server/cli/commands.h"
#include "server/http/http_server.h"
#include "server/service/executor/slurm_executor.h"
#include "server/service/sqlite_backend.h"
#include "server/service/workers.h"
#include "server/store/user_store.h"

namespace handkin::cli {
namespace {

struct ServeArgs {
  std::string listen = "127.0.0.1:8080";
  std::string data = "handkin-data";
  int workers = 0;
  int io_threads = 2;
  double upload_limit_mb = 4096;
  double lease_seconds = 30;
  double full_validation_limit_mb = 2048;
  int read_timeout_seconds = 30;
  int handler_threads = 4;
  int max_connections = 512;
  int max_connections_per_client = 128;
  double min_upload_rate_kbps = 64;
  int upload_rate_window_seconds = 30;
  double max_volume_mb = 4096;
  std::string executor = "local";
  SlurmOptions slurm;
};

int RunServe(const ServeArgs& a) {
  const size_t colon = a.listen.rfind(':');
  int port = -1;
  if (colon != std::string::npos) port = std::atoi(a.listen.c_str() + colon + 1);
  if (colon == std::string::npos || port < 0 || port > 65535) {
    return ReportError(InvalidArgumentError(
        "listen-invalid", fmt::format("--listen '{}' must be ADDRESS:PORT", a.listen)));
  }
  // The signals are taken by sigwait below, not by a handler at a random moment.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  // Where registrations run: checked before anything starts, so a wrong flag is a message now
  // and not a failed job later.
  std::unique_ptr<RegistrationExecutor> executor;
  if (a.executor == "slurm") {
    auto slurm = MakeSlurmExecutor(a.slurm);
    if (!slurm.ok()) return ReportError(slurm.status());
    executor = std::move(*slurm);
  } else {
    executor = MakeLocalExecutor();
  }

  BackendOptions b;
  b.full_validation_limit_bytes = static_cast<int64_t>(a.full_validation_limit_mb * 1024 * 1024);
  b.max_volume_bytes = static_cast<int64_t>(a.max_volume_mb * 1024 * 1024);
  auto backend = SqliteBackend::Open(a.data, b);
  if (!backend.ok()) return ReportError(backend.status());
  const api::RouteTable routes = api::V1RouteTable(**backend);
  api::Router router;
  api::AddRoutes(routes, **backend, router);
  HttpServerOptions http;
  http.address = a.listen.substr(0, colon);
  http.port = static_cast<uint16_t>(port);
  http.io_threads = a.io_threads;
  http.upload_limit = static_cast<uint64_t>(a.upload_limit_mb * 1024 * 1024);
  http.upload_dir = (*backend)->TempDir();
  http.read_timeout = std::chrono::seconds(a.read_timeout_seconds);
  http.handler_threads = a.handler_threads;
  http.max_connections = a.max_connections;
  http.max_connections_per_client = a.max_connections_per_client;
  http.min_upload_bytes_per_second = static_cast<uint64_t>(a.min_upload_rate_kbps * 1024);
  http.upload_rate_window = std::chrono::seconds(a.upload_rate_window_seconds);
  HttpServer server(router, http);
  if (Status s = server.Start(); !s.ok()) return ReportError(s);
  WorkerOptions w;
  w.workers = a.workers;
  w.lease_seconds = a.lease_seconds;
  w.executor = executor.get();
  WorkerPool workers(**backend, w);
  workers.Start();
  fmt::print(
      "handkin: listening on http://{}:{} (data {}{})\n", http.address, server.port(), a.data,
      a.executor == "slurm" ? ", registrations on Slurm partition " + a.slurm.partition : "");
  std::fflush(stdout);

  int signal = 0;
  sigwait(&signals, &signal);
  spdlog::info("signal {}: stopping", signal);
  server.Stop();   // no new requests
  workers.Stop();  // running jobs handed back to the queue
  fmt::print("handkin: stopped\n");
  return 0;
}

struct UserArgs {
  std::string name;
  std::string data = "handkin-data";
  bool admin = false;
};

int RunUserAdd(const UserArgs& a) {
  auto backend = SqliteBackend::Open(a.data);
  if (!backend.ok()) return ReportError(backend.status());
  auto db = (*backend)->Db();
  if (!db.ok()) return ReportError(db.status());
  auto user = UserStore(**db).Create(a.name, a.admin);
  if (!user.ok()) return ReportError(user.status());
  fmt::print("{}\n", user->token);
  std::fprintf(stderr, "handkin: user %s%s created; the token above is shown only once\n",
               a.name.c_str(), a.admin ? " (admin)" : "");
  return 0;
}

}  // namespace

void RegisterServeCommand(CLI::App& app) {
  auto a = std::make_shared<ServeArgs>();
  CLI::App* cmd = app.add_subcommand("serve", "Run the HTTP service until SIGTERM or SIGINT");
  cmd->add_option("--listen", a->listen, "ADDRESS:PORT (port 0: any free port)")
      ->capture_default_str();
  cmd->add_option("--data", a->data, "data directory (database and uploaded files)")
      ->envname("HANDKIN_DATA")
      ->capture_default_str();
  cmd->add_option("--workers", a->workers,
                  "jobs run at once (0: one per core); each job's parallel work uses all cores")
      ->capture_default_str();
  cmd->add_option("--io-threads", a->io_threads, "HTTP threads")->capture_default_str();
  cmd->add_option("--upload-limit-mb", a->upload_limit_mb, "largest upload (MiB)")
      ->capture_default_str();
  cmd->add_option("--lease-seconds", a->lease_seconds,
                  "a job's lease: how long a dead worker's job waits before another takes it")
      ->capture_default_str()
      ->check(CLI::Range(0.5, 86400.0));
  cmd->add_option("--read-timeout-seconds", a->read_timeout_seconds,
                  "close connections whose headers or small bodies do not arrive in time")
      ->capture_default_str();
  cmd->add_option("--full-validation-limit-mb", a->full_validation_limit_mb,
                  "uploads larger than this are checked by their header only (memory bound)")
      ->capture_default_str();
  cmd->add_option("--handler-threads", a->handler_threads,
                  "threads for slow requests (validating uploads, building bundles)")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  cmd->add_option("--max-connections", a->max_connections,
                  "connections at once; beyond it new ones get 503")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--max-connections-per-client", a->max_connections_per_client,
                  "connections at once from one address; beyond it new ones get 503")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--min-upload-rate-kbps", a->min_upload_rate_kbps,
                  "uploads slower than this (KiB/s, averaged over --upload-rate-window) are cut")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e7));
  cmd->add_option("--upload-rate-window", a->upload_rate_window_seconds,
                  "seconds over which an upload's rate is measured (and longest pause)")
      ->capture_default_str()
      ->check(CLI::Range(1, 3600));
  cmd->add_option("--max-volume-mb", a->max_volume_mb,
                  "memory one uploaded volume may need (voxel data + decoded copy, MiB); "
                  "larger headers are refused before anything is allocated")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 1e7));
  cmd->add_option("--executor", a->executor,
                  "where registrations run: local (this machine's workers) or slurm (array jobs)")
      ->capture_default_str()
      ->check(CLI::IsMember({"local", "slurm"}));
  cmd->add_option("--slurm-partition", a->slurm.partition, "Slurm partition of the array jobs");
  cmd->add_option("--shared-dir", a->slurm.shared_dir,
                  "absolute folder the server and every node see at the same path (inputs, "
                  "results, logs of the tasks; never the database)");
  cmd->add_option("--slurm-account", a->slurm.account, "sbatch --account");
  cmd->add_option("--slurm-time", a->slurm.time_limit, "sbatch --time of one task")
      ->capture_default_str();
  cmd->add_option("--slurm-cpus-per-task", a->slurm.cpus_per_task,
                  "sbatch --cpus-per-task (the task's threads)")
      ->capture_default_str();
  cmd->add_option("--slurm-max-attempts", a->slurm.max_task_attempts,
                  "runs of a failing task before its job fails")
      ->capture_default_str();
  cmd->add_option("--slurm-poll-seconds", a->slurm.poll_seconds,
                  "seconds between looks at squeue and the results")
      ->capture_default_str();
  cmd->add_option("--slurm-lost-after-seconds", a->slurm.lost_after_seconds,
                  "a task neither in squeue/sacct nor with a result this long is run again")
      ->capture_default_str();
  cmd->add_option("--slurm-handkin", a->slurm.handkin,
                  "the handkin binary the tasks run, as the nodes see it (default: this one)");
  cmd->callback([a] { ExitCode() = RunServe(*a); });

  auto u = std::make_shared<UserArgs>();
  CLI::App* user = app.add_subcommand("user", "Manage the service's users");
  user->require_subcommand(1);
  CLI::App* add = user->add_subcommand("add", "Create a user and print its bearer token");
  add->add_option("NAME", u->name, "user name")->required();
  add->add_option("--data", u->data, "data directory")
      ->envname("HANDKIN_DATA")
      ->capture_default_str();
  add->add_flag("--admin", u->admin, "may see every user's hands");
  add->callback([u] { ExitCode() = RunUserAdd(*u); });
}

}  // namespace handkin::cli
