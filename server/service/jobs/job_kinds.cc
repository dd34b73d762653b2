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
  std::lock_guard lock(report_mutex_);
  reported_done_ = done;
  reported_total_ = total;
  reported_message_ = std::string(message);
  StatusOr<Database*> db = backend_.Db();
  const Status s = db.ok()
                       ? JobStore(**db).Heartbeat(job_.id, worker_, done, total, message, lease_)
                       : db.status();
  if (!s.ok() && !stop_) {
    stop_status_ = s;
    stop_ = true;
  }
}

void JobProgress::Renew() {
  int64_t done = 0, total = 0;
  std::string message;
  {
    std::lock_guard lock(report_mutex_);
    done = reported_done_;
    total = reported_total_;
    message = reported_message_;
  }
  Report(done, total, message);
}

LeaseKeeper::LeaseKeeper(JobProgress& progress)
    : progress_(progress), thread_([this] { Loop(); }) {}

LeaseKeeper::~LeaseKeeper() {
  {
    std::lock_guard lock(mutex_);
    done_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void LeaseKeeper::Loop() {
  const auto period = std::chrono::duration<double>(progress_.lease_seconds() / 3);
  std::unique_lock lock(mutex_);
  while (!wake_.wait_for(lock, period, [this] { return done_; })) {
    lock.unlock();
    progress_.Renew();
    lock.lock();
  }
}

}  // namespace handkin
