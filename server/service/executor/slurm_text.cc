#include "server/service/executor/slurm_text.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <set>
#include <sstream>

#include "core/hand/topology.h"
#include "core/io/json_parse.h"
#include "core/io/pose_json.h"

namespace handkin {
namespace {

bool Digits(const std::string& s, size_t most) {
  return !s.empty() && s.size() <= most &&
         std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}
bool IsTaskIndex(const std::string& s) {
  return Digits(s, 9);
}
bool IsJobId(const std::string& s) {
  return Digits(s, 18);
}

}  // namespace

// "0-3,5,7-8" for {0,1,2,3,5,7,8}: sbatch --array's list.
std::string ArraySpec(std::vector<int64_t> tasks) {
  std::sort(tasks.begin(), tasks.end());
  std::string out;
  for (size_t i = 0; i < tasks.size();) {
    size_t j = i;
    while (j + 1 < tasks.size() && tasks[j + 1] == tasks[j] + 1) ++j;
    if (!out.empty()) out += ',';
    out += j == i ? fmt::format("{}", tasks[i]) : fmt::format("{}-{}", tasks[i], tasks[j]);
    i = j + 1;
  }
  return out;
}

// Slurm's job states that end a task without its result: it is run again.
bool IsFailedState(const std::string& state) {
  static const std::set<std::string> failed = {
      "FAILED",   "TIMEOUT",   "NODE_FAIL", "OUT_OF_MEMORY", "BOOT_FAIL",
      "DEADLINE", "PREEMPTED", "CANCELLED", "REVOKED",       "SPECIAL_EXIT"};
  // sacct writes "CANCELLED by 0".
  return failed.count(state.substr(0, state.find(' '))) > 0;
}

bool IsActiveState(const std::string& state) {
  return !state.empty() && state != "COMPLETED" && !IsFailedState(state);
}

void ParseSqueueStates(const std::string& text, TaskStates& states, TaskStates* reasons) {
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    const size_t a = line.find('|'), b = line.find('|', a + 1);
    if (a == std::string::npos || b == std::string::npos) continue;
    const std::string task = line.substr(a + 1, b - a - 1);
    if (!IsTaskIndex(task) || !IsJobId(line.substr(0, a))) continue;
    // STATE, or STATE|REASON (%r: why a task is pending - "Resources", "QOSMaxJobsPerUserLimit").
    const size_t c = line.find('|', b + 1);
    const std::pair<std::string, int64_t> key{line.substr(0, a), std::stoll(task)};
    states[key] = line.substr(b + 1, c == std::string::npos ? std::string::npos : c - b - 1);
    if (reasons && c != std::string::npos) (*reasons)[key] = line.substr(c + 1, 100);
  }
}

void ParseSacctStates(const std::string& text, TaskStates& states) {
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    const size_t bar = line.find('|'), underscore = line.find('_');
    if (bar == std::string::npos || underscore == std::string::npos || underscore > bar) continue;
    const std::string task = line.substr(underscore + 1, bar - underscore - 1);
    if (!IsTaskIndex(task) || !IsJobId(line.substr(0, underscore))) continue;
    states.try_emplace({line.substr(0, underscore), std::stoll(task)}, line.substr(bar + 1));
  }
}

StatusOr<std::vector<PoseRow>> TaskResultPoses(std::string_view text, const std::string& posture,
                                               const std::string& bones) {
  auto bad = [](const std::string& why) {
    return InvalidArgumentError("slurm-result-invalid", why);
  };
  if (static_cast<int64_t>(text.size()) > kMaxTaskResultBytes) return bad("larger than 16 MiB");
  const StatusOr<nlohmann::json> doc = ParseJson(text);
  if (!doc.ok()) return bad(doc.status().message());
  if (!doc->is_object() || !doc->contains("poses") || !(*doc)["poses"].is_array())
    return bad("no \"poses\" array");
  // Checked as the pose documents they must be, and kept as the task wrote them: the bytes a
  // local registration stores (a decoded and encoded again pose differs in the last bits).
  std::set<std::string> expected;
  for (size_t at = 0; at < bones.size();) {
    const size_t comma = std::min(bones.find(',', at), bones.size());
    expected.insert(bones.substr(at, comma - at));
    at = comma + 1;
  }
  std::vector<PoseRow> poses;
  std::set<std::string> seen;
  for (const nlohmann::json& p : (*doc)["poses"]) {
    StatusOr<PoseRecord> pose = PoseRecordFromJson(p);
    if (!pose.ok()) return bad(pose.status().message());
    if (pose->posture != posture) return bad("a pose of another posture");
    const std::string bone(NameOf(pose->bone));
    if (!seen.insert(bone).second) return bad("two poses of one bone");
    if (!expected.count(bone)) return bad("a pose of " + bone + ", which the task was not given");
    poses.push_back({posture, bone, DumpJson(p)});
  }
  if (seen != expected) return bad("not every bone the task was given has a pose");
  return poses;
}

}  // namespace handkin
