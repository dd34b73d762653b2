#include "api/records.h"

#include <array>

namespace handkin {
namespace {

constexpr std::array<std::string_view, 5> kStateNames = {"queued", "running", "succeeded", "failed",
                                                         "cancelled"};

}  // namespace

std::string_view NameOf(JobKind kind) {
  static constexpr std::array<std::string_view, 3> kNames = {"ingest", "registration", "fit"};
  return kNames[static_cast<size_t>(kind)];
}

std::optional<JobKind> JobKindFromName(std::string_view name) {
  for (JobKind k : {JobKind::kIngest, JobKind::kRegistration, JobKind::kFit}) {
    if (NameOf(k) == name) return k;
  }
  return std::nullopt;
}

std::string_view NameOf(JobState state) {
  return kStateNames[static_cast<size_t>(state)];
}

std::optional<JobState> JobStateFromName(std::string_view name) {
  for (size_t i = 0; i < kStateNames.size(); ++i) {
    if (kStateNames[i] == name) return static_cast<JobState>(i);
  }
  return std::nullopt;
}

}  // namespace handkin
