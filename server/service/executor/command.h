// Running a program of the cluster's (sbatch, squeue, sacct, scancel) and reading what it
// prints. No shell: the arguments go to the program as they are, so nothing in them (a
// posture name, a folder) is ever interpreted. The program is found on PATH.
#pragma once

#include <string>
#include <vector>

#include "core/util/status.h"

namespace handkin {

struct CommandResult {
  int exit_code = -1;  // 128 + N when killed by signal N
  std::string out, err;
};

struct CommandOptions {
  double timeout_seconds = 60;        // then SIGKILL, and kUnavailable "command-timeout"
  size_t max_output_bytes = 4 << 20;  // per stream; more is read and dropped
};

// Runs argv[0] (searched on PATH) with the other arguments and waits for it. The Status is an
// error only when it could not be run or did not end in time ("command-not-found",
// "command-timeout"); a program that ran and failed is an OK result with its exit code.
StatusOr<CommandResult> RunCommand(const std::vector<std::string>& argv,
                                   const CommandOptions& options = {});

}  // namespace handkin
