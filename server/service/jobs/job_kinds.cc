// The table of job kinds, and the progress every runner reports through.
#include <fmt/format.h>

#include <algorithm>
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

const JobKindEntry* FindJobKind(std::string_view name) {
  const std::optional<JobKind> kind = JobKindFromName(name);
  if (!kind) return nullptr;
  for (const JobKindEntry& e : kJobKinds) {
    if (e.kind == *kind) return &e;
  }
  return nullptr;
}

void JobProgress::Update(int64_t done, int64_t total, std::string_view message) {
  // Held while storing, as before phases: pool threads' updates reach the store one at a time.
  std::lock_guard lock(mutex_);
  const auto now = std::chrono::steady_clock::now();
  if (done < total && now - last_ < std::chrono::milliseconds(500)) return;
  last_ = now;
  const auto [d, t] = Placed(done, total);
  Store(d, t, message);
}

void JobProgress::SetPhase(int64_t base, int64_t width, int64_t total) {
  std::lock_guard lock(mutex_);
  base_ = base;
  width_ = width;
  phases_total_ = total;
}

std::pair<int64_t, int64_t> JobProgress::Placed(int64_t done, int64_t total) const {
  if (phases_total_ <= 0) return {done, total};
  const double share = total > 0 ? std::clamp(static_cast<double>(done) / total, 0.0, 1.0) : 0.0;
  return {base_ + static_cast<int64_t>(share * static_cast<double>(width_)), phases_total_};
}

void JobProgress::Report(int64_t done, int64_t total, std::string_view message) {
  std::pair<int64_t, int64_t> placed;
  {
    std::lock_guard lock(mutex_);
    placed = Placed(done, total);
  }
  Store(placed.first, placed.second, message);
}

void JobProgress::Store(int64_t done, int64_t total, std::string_view message) {
  StatusOr<Database*> db = backend_.Db();
  Stop(db.ok() ? JobStore(**db).Heartbeat(job_.id, worker_, done, total, message, lease_)
               : db.status());
}

void JobProgress::Renew() {
  StatusOr<Database*> db = backend_.Db();
  Stop(db.ok() ? JobStore(**db).RenewLease(job_.id, worker_, lease_) : db.status());
}

bool JobProgress::CancelRequested() {
  std::lock_guard lock(report_mutex_);
  return stop_ && stop_status_.code() == StatusCode::kCancelled;
}

void JobProgress::Stop(const Status& why) {
  if (why.ok()) return;
  std::lock_guard lock(report_mutex_);
  if (stop_) return;  // the first reason stands
  stop_status_ = why;
  stop_ = true;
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
  // A third of the lease, within what a wait can express (--lease-seconds is checked too).
  const double seconds = std::clamp(progress_.lease_seconds() / 3, 0.05, 3600.0);
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(seconds));
  std::unique_lock lock(mutex_);
  while (!wake_.wait_for(lock, period, [this] { return done_; })) {
    lock.unlock();
    // Nothing may escape a thread: a failure to renew stops the job, not the server.
    try {
      progress_.Renew();
    } catch (const std::exception& e) {
      progress_.Stop(InternalError(fmt::format("renewing the job's lease: {}", e.what())));
    }
    lock.lock();
  }
}

}  // namespace handkin
