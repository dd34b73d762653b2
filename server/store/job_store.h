// The durable job queue (docs/design.md's Jobs): rows of the jobs table moving
//   queued -> running -> succeeded | failed | cancelled
// under leases. A worker claims a job and holds it by renewing its lease with every progress
// report; a job whose worker died (its lease ran out) is claimed again by the next worker, up
// to max_attempts. Every change is one BEGIN IMMEDIATE transaction, so any number of workers
// and processes may share the database.
//
//   JobStore jobs(db);
//   auto job = jobs.Claim("worker-1", /*lease_seconds=*/30);   // nullopt: nothing to do
//   jobs.Heartbeat(id, "worker-1", done, total, "p03 MC2", 30);  // kCancelled: stop now
//   jobs.Succeed(id, "worker-1", R"({"model": "..."})");
//
// Workers must make their work idempotent (results keyed by what they describe, replaced
// rather than added), since a job whose lease ran out may run twice.
#pragma once

#include <functional>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "api/records.h"
#include "core/util/clock.h"
#include "core/util/ids.h"
#include "core/util/status.h"
#include "server/store/database.h"

namespace handkin {

class JobStore {
 public:
  explicit JobStore(Database& db, Clock clock = &WallClock) : db_(db), clock_(std::move(clock)) {}

  StatusOr<Job> Enqueue(const NewJob& job);
  StatusOr<Job> Get(const std::string& id);  // kNotFound "job-not-found"
  // The newest first; `hand_id` filters when given.
  StatusOr<std::vector<Job>> List(const std::optional<std::string>& hand_id, int limit, int offset);

  // The oldest queued job, or a running one whose lease has run out, now leased to `worker`
  // (attempts + 1). A job that has used up its attempts is failed instead
  // ("job-attempts-exhausted") and the next one is tried. A hand's registration waits while
  // another of the same hand runs. nullopt: nothing to do.
  StatusOr<std::optional<Job>> Claim(const std::string& worker, double lease_seconds);

  // Progress and a renewed lease. kFailedPrecondition "job-lease-lost" when the job is no
  // longer this worker's (its lease ran out and another claimed it, or it finished); kCancelled
  // when a cancel was requested: the worker stops and calls AcknowledgeCancel.
  Status Heartbeat(const std::string& id, const std::string& worker, int64_t done, int64_t total,
                   std::string_view message, double lease_seconds);
  // Renews the lease only (the progress stays as last reported): kCancelled and
  // "job-lease-lost" as Heartbeat.
  Status RenewLease(const std::string& id, const std::string& worker, double lease_seconds);
  Status Succeed(const std::string& id, const std::string& worker, std::string_view result);
  Status Fail(const std::string& id, const std::string& worker, std::string_view error);
  Status AcknowledgeCancel(const std::string& id, const std::string& worker);
  // A stopping server hands its unfinished job back (queued again, the attempt not counted).
  Status Release(const std::string& id, const std::string& worker);

  // Queued: cancelled at once. Running: cancel requested (its worker stops at its next
  // heartbeat). Finished: kFailedPrecondition "job-finished".
  StatusOr<Job> Cancel(const std::string& id);

  // The oldest queued or running job of `kind` for the hand, if any.
  StatusOr<std::optional<Job>> FirstActive(JobKind kind, const std::string& hand_id);
  // Whether a job of `kind` for the hand is queued whose parameter `param` is `value`.
  StatusOr<bool> IsQueued(JobKind kind, const std::string& hand_id, std::string_view param,
                          const std::string& value);
  // Whether any job of these kinds is queued or running (for any hand).
  StatusOr<bool> AnyActive(std::initializer_list<JobKind> kinds);
  // Whether a job of `kind` is queued (not running) for the hand.
  StatusOr<bool> AnyQueued(JobKind kind, const std::string& hand_id);
  // The hand's latest succeeded job of `kind`, if any.
  StatusOr<std::optional<Job>> LatestSucceeded(JobKind kind, const std::string& hand_id);
  // The string parameter `param` of the hand's latest succeeded job of `kind`, if any.
  StatusOr<std::optional<std::string>> LatestSucceededParam(JobKind kind,
                                                            const std::string& hand_id,
                                                            std::string_view param);

 private:
  // The job whose id is the first column of the statement's first row, if it has one.
  StatusOr<std::optional<Job>> JobNamedBy(Statement& s);
  // Finishes a running job held by `worker` in `state`, setting one JSON column.
  Status Finish(const std::string& id, const std::string& worker, JobState state,
                const char* column, std::optional<std::string_view> json);
  Database& db_;
  Clock clock_;
};

}  // namespace handkin
