// What the Slurm executor reads from outside the server (server/service/executor/slurm_text.h):
// squeue's and sacct's task lines, and a task's result file on the shared folder, which
// anybody who can write there may have replaced. The first byte picks the reader, the rest is
// its input. A result is refused with a 4xx problem or gives pose rows of its posture, one per
// bone, each a pose document that reads back; task lines give task indices whose array list
// (ArraySpec) names exactly them.
#include <cstdint>
#include <set>
#include <string>
#include <string_view>

#include "core/io/json_parse.h"
#include "core/io/pose_json.h"
#include "server/service/executor/slurm_text.h"
#include "tests/fuzz/fuzz_checks.h"

using handkin::fuzz::Check;

namespace {

// The indices an sbatch --array list names ("0-3,5").
std::set<int64_t> Expand(const std::string& spec) {
  std::set<int64_t> out;
  size_t at = 0;
  while (at < spec.size()) {
    size_t end = spec.find(',', at);
    if (end == std::string::npos) end = spec.size();
    const std::string part = spec.substr(at, end - at);
    const size_t dash = part.find('-');
    const int64_t a = std::stoll(part.substr(0, dash));
    const int64_t b = dash == std::string::npos ? a : std::stoll(part.substr(dash + 1));
    for (int64_t i = a; i <= b && out.size() < 100000; ++i) out.insert(i);
    at = end + 1;
  }
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string text(handkin::fuzz::AsText(data + 1, size - 1));
  switch (data[0] % 3) {
    case 0:
    case 1: {
      handkin::TaskStates states;
      if (data[0] % 3 == 0) {
        handkin::TaskStates reasons;
        handkin::ParseSqueueStates(text, states, &reasons);
        for (const auto& [key, reason] : reasons) {
          Check(states.count(key) == 1, "a reason only for a task with a state");
          Check(reason.size() <= 100, "a reason of at most 100 bytes");
        }
      } else {
        handkin::ParseSacctStates(text, states);
      }
      std::set<int64_t> tasks;
      for (const auto& [key, state] : states) {
        Check(key.second >= 0 && key.second < 1000000000, "a task index of at most 9 digits");
        Check(state.find('\n') == std::string::npos, "a state is one line");
        (void)handkin::IsFailedState(state);
        tasks.insert(key.second);
      }
      if (!tasks.empty() && tasks.size() < 1000) {
        const std::string spec = handkin::ArraySpec({tasks.begin(), tasks.end()});
        Check(Expand(spec) == tasks, "the array list names exactly the tasks", spec);
      }
      handkin::fuzz::Say("task lines", std::to_string(states.size()) + " tasks");
      return 0;
    }
    default: {
      const auto poses = handkin::TaskResultPoses(text, "p01", "MC3");
      if (!poses.ok()) {
        handkin::fuzz::CheckRefusal(poses.status(), "TaskResultPoses");
        return 0;
      }
      std::set<std::string> bones;
      for (const handkin::PoseRow& row : *poses) {
        Check(row.posture == "p01", "every pose is of the task's posture");
        Check(bones.insert(row.bone).second, "no bone twice");
        Check(row.bone == "MC3", "only the bones the task was given");
        const auto doc = handkin::ParseJson(row.document);
        Check(doc.ok(), "a stored pose document is JSON");
        const auto back = handkin::PoseRecordFromJson(*doc);
        Check(back.ok(), "a stored pose document reads back as a pose");
      }
      handkin::fuzz::Say("TaskResultPoses", std::to_string(poses->size()) + " poses");
      return 0;
    }
  }
}
