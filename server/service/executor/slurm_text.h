// The text the Slurm executor reads and writes, apart from the running of it: sbatch's array
// lists, what squeue and sacct print about tasks, and a task's result file. Everything read
// here comes from outside the server - the cluster's commands, files on a shared file system
// other users may write - and is checked before it is believed (tests/fuzz/ runs it).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "api/records.h"
#include "core/util/status.h"

namespace handkin {

// "0-3,5,7-8" for {0,1,2,3,5,7,8}: sbatch --array's list (any order in, sorted out).
std::string ArraySpec(std::vector<int64_t> tasks);

// (array job id, task index) -> Slurm state ("RUNNING", "FAILED", "CANCELLED by 0", ...).
using TaskStates = std::map<std::pair<std::string, int64_t>, std::string>;

// Adds the tasks of `squeue --array --format=%F|%K|%T[|%r]` lines ("12|3|RUNNING",
// "12|4|PENDING|Resources"), and with `reasons` each task's reason (at most 100 bytes). Lines
// of another shape (a pending range "12|[2-3]|PENDING", an error, a blank) are skipped.
void ParseSqueueStates(const std::string& text, TaskStates& states, TaskStates* reasons = nullptr);
// Adds the tasks of `sacct --parsable2 --format=JobID,State` lines ("12_3|COMPLETED") that
// squeue did not report; other lines are skipped.
void ParseSacctStates(const std::string& text, TaskStates& states);

// Whether a state ends a task without its result (FAILED, TIMEOUT, NODE_FAIL, OUT_OF_MEMORY,
// CANCELLED, PREEMPTED, ...): the task is run again.
bool IsFailedState(const std::string& state);
// Whether a task in this state may still run and write its result: known to Slurm ("" is
// not), not COMPLETED, not failed (PENDING, RUNNING, COMPLETING, SUSPENDED, ...).
bool IsActiveState(const std::string& state);

inline constexpr int64_t kMaxTaskResultBytes = int64_t{16} << 20;  // 19 poses: ~100 KB

// A task's result file (`handkin register --out`: {"poses": [pose document, ...]}) as the pose
// rows of `posture`: every document a valid pose (core/io/pose_json.h) of that posture, one
// per bone of `bones` ("MC2,PP2": the bones in both its point sets, each answered) and no
// other, each kept as written. kInvalidArgument "slurm-result-invalid" otherwise.
StatusOr<std::vector<PoseRow>> TaskResultPoses(std::string_view text, const std::string& posture,
                                               const std::string& bones);

}  // namespace handkin
