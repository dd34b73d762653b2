// Progress on the command line: one line on stderr, rewritten in place on a terminal, a new
// line every few seconds otherwise (logs, CI).
#pragma once

#include <chrono>
#include <mutex>
#include <string>

#include "core/util/progress.h"

namespace handkin::cli {

class ConsoleProgress final : public Progress {
 public:
  explicit ConsoleProgress(std::string label, bool quiet = false);
  ~ConsoleProgress() override;

  void Update(int64_t done, int64_t total, std::string_view message) override;
  // Ends the line (called by the destructor too).
  void Finish();

 private:
  std::mutex mu_;
  std::string label_;
  bool quiet_;
  bool tty_;
  bool open_line_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_{};
};

}  // namespace handkin::cli
