#include "server/cli/console_progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>

namespace handkin::cli {

ConsoleProgress::ConsoleProgress(std::string label, bool quiet)
    : label_(std::move(label)),
      quiet_(quiet),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()) {}

ConsoleProgress::~ConsoleProgress() {
  Finish();
}

void ConsoleProgress::Update(int64_t done, int64_t total, std::string_view message) {
  if (quiet_) return;
  std::lock_guard lock(mu_);
  const auto now = std::chrono::steady_clock::now();
  const bool last = done >= total;
  const auto interval = tty_ ? std::chrono::milliseconds(100) : std::chrono::milliseconds(3000);
  if (!last && now - last_print_ < interval) return;
  last_print_ = now;
  const double seconds = std::chrono::duration<double>(now - start_).count();
  const int percent = total > 0 ? static_cast<int>(100 * done / total) : 100;
  const std::string line =
      fmt::format("[{}] {:3d}% {}/{} {:.1f}s {}", label_, percent, done, total, seconds, message);
  if (tty_) {
    std::fprintf(stderr, "\r\033[K%s", line.c_str());
    open_line_ = true;
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  std::fflush(stderr);
}

void ConsoleProgress::Finish() {
  std::lock_guard lock(mu_);
  if (open_line_) std::fprintf(stderr, "\n");
  open_line_ = false;
}

}  // namespace handkin::cli
