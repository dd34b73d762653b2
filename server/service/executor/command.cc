#include "server/service/executor/command.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

extern char** environ;

namespace handkin {
namespace {

// Both ends of a pipe, closed when it goes.
struct Pipe {
  int fd[2] = {-1, -1};
  ~Pipe() {
    for (int f : fd)
      if (f >= 0) close(f);
  }
  void CloseEnd(int i) {
    if (fd[i] >= 0) close(fd[i]);
    fd[i] = -1;
  }
};

}  // namespace

StatusOr<CommandResult> RunCommand(const std::vector<std::string>& argv,
                                   const CommandOptions& options) {
  if (argv.empty()) return InvalidArgumentError("command-invalid", "no program to run");
  Pipe out, err;
  if (pipe2(out.fd, O_CLOEXEC) != 0 || pipe2(err.fd, O_CLOEXEC) != 0)
    return InternalError(fmt::format("pipe: {}", std::strerror(errno)));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, out.fd[1], 1);
  posix_spawn_file_actions_adddup2(&actions, err.fd[1], 2);
  // Nothing else of the server's (sockets, files other threads opened without O_CLOEXEC).
  posix_spawn_file_actions_addclosefrom_np(&actions, 3);
  // The server blocks SIGTERM and SIGINT (it takes them with sigwait); the program must not
  // inherit that, nor any ignored signal.
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  sigset_t none, all;
  sigemptyset(&none);
  sigfillset(&all);
  posix_spawnattr_setsigmask(&attributes, &none);
  posix_spawnattr_setsigdefault(&attributes, &all);
  // Its own process group, so that a timeout kills what it started too.
  posix_spawnattr_setpgroup(&attributes, 0);
  posix_spawnattr_setflags(&attributes,
                           POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETPGROUP);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int spawned = posix_spawnp(&pid, args[0], &actions, &attributes, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attributes);
  if (spawned != 0) {
    return NotFoundError("command-not-found",
                         fmt::format("cannot run {}: {}", argv[0], std::strerror(spawned)));
  }
  out.CloseEnd(1);
  err.CloseEnd(1);

  CommandResult result;
  std::string* sinks[2] = {&result.out, &result.err};
  pollfd fds[2] = {{out.fd[0], POLLIN, 0}, {err.fd[0], POLLIN, 0}};
  for (const pollfd& f : fds) fcntl(f.fd, F_SETFL, O_NONBLOCK);
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(options.timeout_seconds);
  char buffer[65536];
  // Reads what is there now; false at the end of both streams.
  auto drain = [&]() {
    for (int i = 0; i < 2; ++i) {
      while (fds[i].fd >= 0) {
        const ssize_t n = read(fds[i].fd, buffer, sizeof buffer);
        if (n > 0) {
          const size_t room =
              options.max_output_bytes - std::min(options.max_output_bytes, sinks[i]->size());
          sinks[i]->append(buffer, std::min(room, static_cast<size_t>(n)));
        } else if (n < 0 && errno == EINTR) {
          continue;
        } else {
          if (n == 0 || errno != EAGAIN) fds[i].fd = -1;  // its end (the Pipe closes it)
          break;
        }
      }
    }
    return fds[0].fd >= 0 || fds[1].fd >= 0;
  };
  // Until the program ends - not its streams: a child it left behind may hold them open.
  int status = 0;
  bool exited = false, timed_out = false;
  while (!exited) {
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) {
      exited = true;
    } else if (done < 0 && errno != EINTR) {
      return InternalError(fmt::format("waiting for {}: {}", argv[0], std::strerror(errno)));
    }
    const bool open = drain();
    if (exited) break;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      break;
    }
    // Woken by output, or every 20 ms to look at the program.
    if (open) {
      poll(fds, 2, static_cast<int>(std::min<int64_t>(left.count(), 20)));
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(std::min<int64_t>(left.count(), 20)));
    }
  }
  if (timed_out) {
    kill(-pid, SIGKILL);  // the program and whatever it started (its own process group)
    kill(pid, SIGKILL);
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    return UnavailableError("command-timeout", fmt::format("{} did not finish within {:.0f} s",
                                                           argv[0], options.timeout_seconds));
  }
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return result;
}

}  // namespace handkin
