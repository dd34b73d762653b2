// The table of job kinds, and the progress every runner reports through.
#include <array>

#include "server/service/jobs/job_kind.h"

namespace handkin {
namespace {

constexpr std::array<JobKindEntry, 3> kJobKinds = {{
    {JobKind::kIngest, &RunIngestJob},
    {JobKind::kRegistration, &RunRegistrationJob},
    {JobKind::kFit, &RunFitJob},
}};

}  // namespace

std::span<const JobKindEntry> JobKinds() {
  return kJobKinds;
}

const JobKindEntry* FindJobKind(std::string_view name) {
  const std::optional<JobKind> kind = JobKindFromName(name);
  if (!kind) return nullptr;
  for (const JobKindEntry& e : kJobKinds) {
    if (e.kind == *kind) return &e;
  }
  return nullptr;
}

void JobProgress::Update(int64_t done, int64_t total, std::string_view message) {
  std::lock_guard lock(mutex_);
  const auto now = std::chrono::steady_clock::now();
  if (done < total && now - last_ < std::chrono::milliseconds(500)) return;
  last_ = now;
  Report(base_ + done, base_total_ > 0 ? base_total_ : total, message);
}

void JobProgress::SetPhase(int64_t base, int64_t total) {
  std::lock_guard lock(mutex_);
  base_ = base;
  base_total_ = total;
}

void JobProgress::Report(int64_t done, int64_t total, std::string_view message) {
  const Status s = jobs_.Heartbeat(job_.id, worker_, done, total, message, lease_);
  if (!s.ok()) {
    stop_ = true;
    stop_status_ = s;
  }
}

}  // namespace handkin
