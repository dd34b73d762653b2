#include "server/store/job_store.h"

#include <fmt/format.h>

#include <array>
#include <chrono>
#include <random>

namespace handkin {
namespace {

constexpr const char* kColumns =
    "id, kind, owner_id, hand_id, params, state, cancel_requested, progress_done, "
    "progress_total, message, attempts, max_attempts, lease_owner, lease_expires_at, error, "
    "result, created_at, started_at, finished_at";

std::optional<double> OptionalReal(const Statement& s, int column) {
  if (s.IsNull(column)) return std::nullopt;
  return s.Real(column);
}

Job JobFromRow(const Statement& s) {
  Job j;
  j.id = s.Text(0);
  j.kind = s.Text(1);
  j.owner_id = s.OptionalText(2);
  j.hand_id = s.OptionalText(3);
  j.params = s.Text(4);
  j.state = JobStateFromName(s.Text(5)).value_or(JobState::kFailed);
  j.cancel_requested = s.Int(6) != 0;
  j.progress_done = s.Int(7);
  j.progress_total = s.Int(8);
  j.message = s.Text(9);
  j.attempts = static_cast<int>(s.Int(10));
  j.max_attempts = static_cast<int>(s.Int(11));
  j.lease_owner = s.OptionalText(12);
  j.lease_expires_at = OptionalReal(s, 13);
  j.error = s.OptionalText(14);
  j.result = s.OptionalText(15);
  j.created_at = s.Real(16);
  j.started_at = OptionalReal(s, 17);
  j.finished_at = OptionalReal(s, 18);
  return j;
}

Status LeaseLost(const std::string& id, const std::string& worker) {
  return FailedPreconditionError("job-lease-lost",
                                 fmt::format("job {} is no longer leased to {}", id, worker));
}

// Runs a lease-renewing UPDATE ... RETURNING cancel_requested: no row means the lease is not
// `worker`'s any more; a requested cancel is kCancelled.
Status LeaseRenewed(Statement& s, const std::string& id, const std::string& worker) {
  HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
  if (!row) return LeaseLost(id, worker);
  const bool cancel = s.Int(0) != 0;
  HANDKIN_RETURN_IF_ERROR(s.Run());
  if (cancel) return CancelledError(fmt::format("job {} was cancelled", id));
  return Status::Ok();
}

}  // namespace

StatusOr<Job> JobStore::Enqueue(const NewJob& job) {
  if (job.max_attempts < 1) {
    return InvalidArgumentError("job-invalid", "a job needs at least one attempt");
  }
  const std::string id = NewId();
  Statement s = db_.Prepare(
      "INSERT INTO jobs (id, kind, owner_id, hand_id, params, max_attempts, created_at) "
      "VALUES (?, ?, ?, ?, ?, ?, ?)");
  s.Bind(1, id).Bind(2, job.kind).Bind(3, job.owner_id).Bind(4, job.hand_id);
  s.Bind(5, job.params).Bind(6, job.max_attempts).Bind(7, clock_());
  HANDKIN_RETURN_IF_ERROR(s.Run());
  return Get(id);
}

StatusOr<Job> JobStore::Get(const std::string& id) {
  Statement s = db_.Prepare(fmt::format("SELECT {} FROM jobs WHERE id = ?", kColumns));
  s.Bind(1, id);
  HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
  if (!row) return NotFoundError("job-not-found", fmt::format("no job {}", id));
  return JobFromRow(s);
}

StatusOr<std::vector<Job>> JobStore::List(const std::optional<std::string>& hand_id, int limit,
                                          int offset) {
  Statement s =
      db_.Prepare(fmt::format("SELECT {} FROM jobs WHERE (?1 IS NULL OR hand_id = ?1) "
                              "ORDER BY created_at DESC, id LIMIT ?2 OFFSET ?3",
                              kColumns));
  s.Bind(1, hand_id).Bind(2, limit).Bind(3, offset);
  std::vector<Job> jobs;
  while (true) {
    HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) break;
    jobs.push_back(JobFromRow(s));
  }
  return jobs;
}

StatusOr<std::optional<Job>> JobStore::Claim(const std::string& worker, double lease_seconds) {
  while (true) {
    WriteTransaction tx(db_);
    HANDKIN_RETURN_IF_ERROR(tx.status());
    const double now = clock_();
    // A hand's registrations run one at a time (a second would register the same postures
    // again): one queued while another of its hand runs with a live lease waits.
    Statement pick = db_.Prepare(
        fmt::format("SELECT {} FROM jobs j WHERE (state = 'queued' "
                    "OR (state = 'running' AND lease_expires_at < ?1)) AND NOT (kind = ?2 AND "
                    "EXISTS (SELECT 1 FROM jobs r WHERE r.kind = ?2 AND r.hand_id = j.hand_id "
                    "AND r.id <> j.id AND r.state = 'running' AND r.lease_expires_at >= ?1)) "
                    "ORDER BY created_at, id LIMIT 1",
                    kColumns));
    pick.Bind(1, now).Bind(2, NameOf(JobKind::kRegistration));
    HANDKIN_ASSIGN_OR_RETURN(const bool row, pick.Step());
    if (!row) return std::optional<Job>();
    Job job = JobFromRow(pick);

    if (job.attempts >= job.max_attempts || job.cancel_requested) {
      // Its workers kept dying, or it was cancelled while its worker died: it ends here.
      const bool cancelled = job.cancel_requested;
      Statement end = db_.Prepare(
          "UPDATE jobs SET state = ?, error = ?, lease_owner = NULL, lease_expires_at = NULL, "
          "finished_at = ? WHERE id = ?");
      end.Bind(1, cancelled ? "cancelled" : "failed");
      if (cancelled) {
        end.BindNull(2);
      } else {
        // The problem+json shape every other job error has (api/problem.h's ProblemJson of
        // an aborted Status), written here because the store sits below the API.
        end.Bind(2,
                 fmt::format(R"({{"type": "https://handkin.dev/problems/job-attempts-exhausted", )"
                             R"("title": "conflict", "status": 409, "reason": )"
                             R"("job-attempts-exhausted", "detail": "the job's worker )"
                             R"(stopped {} times before finishing"}})",
                             job.attempts));
      }
      end.Bind(3, now).Bind(4, job.id);
      HANDKIN_RETURN_IF_ERROR(end.Run());
      HANDKIN_RETURN_IF_ERROR(tx.Commit());
      continue;
    }
    Statement take = db_.Prepare(
        "UPDATE jobs SET state = 'running', attempts = attempts + 1, lease_owner = ?, "
        "lease_expires_at = ?, started_at = COALESCE(started_at, ?) WHERE id = ?");
    take.Bind(1, worker).Bind(2, now + lease_seconds).Bind(3, now).Bind(4, job.id);
    HANDKIN_RETURN_IF_ERROR(take.Run());
    HANDKIN_RETURN_IF_ERROR(tx.Commit());
    HANDKIN_ASSIGN_OR_RETURN(Job claimed, Get(job.id));
    return std::optional<Job>(std::move(claimed));
  }
}

Status JobStore::Heartbeat(const std::string& id, const std::string& worker, int64_t done,
                           int64_t total, std::string_view message, double lease_seconds) {
  Statement s = db_.Prepare(
      "UPDATE jobs SET progress_done = ?, progress_total = ?, message = ?, "
      "lease_expires_at = ? WHERE id = ? AND state = 'running' AND lease_owner = ? "
      "RETURNING cancel_requested");
  s.Bind(1, done).Bind(2, total).Bind(3, message).Bind(4, clock_() + lease_seconds);
  s.Bind(5, id).Bind(6, worker);
  return LeaseRenewed(s, id, worker);
}

Status JobStore::RenewLease(const std::string& id, const std::string& worker,
                            double lease_seconds) {
  Statement s = db_.Prepare(
      "UPDATE jobs SET lease_expires_at = ? WHERE id = ? AND state = 'running' AND "
      "lease_owner = ? RETURNING cancel_requested");
  s.Bind(1, clock_() + lease_seconds).Bind(2, id).Bind(3, worker);
  return LeaseRenewed(s, id, worker);
}

Status JobStore::Finish(const std::string& id, const std::string& worker, JobState state,
                        const char* column, std::optional<std::string_view> json) {
  WriteTransaction tx(db_);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  Statement s = db_.Prepare(
      fmt::format("UPDATE jobs SET state = ?, {} = ?, lease_owner = NULL, lease_expires_at = NULL, "
                  "finished_at = ?, progress_done = CASE WHEN ? = 'succeeded' THEN progress_total "
                  "ELSE progress_done END WHERE id = ? AND state = 'running' AND lease_owner = ?",
                  column));
  s.Bind(1, NameOf(state));
  if (json) {
    s.Bind(2, *json);
  } else {
    s.BindNull(2);
  }
  s.Bind(3, clock_()).Bind(4, NameOf(state)).Bind(5, id).Bind(6, worker);
  HANDKIN_RETURN_IF_ERROR(s.Run());
  if (db_.Changes() == 0) return LeaseLost(id, worker);
  return tx.Commit();
}

Status JobStore::Succeed(const std::string& id, const std::string& worker,
                         std::string_view result) {
  return Finish(id, worker, JobState::kSucceeded, "result", result);
}

Status JobStore::Fail(const std::string& id, const std::string& worker, std::string_view error) {
  return Finish(id, worker, JobState::kFailed, "error", error);
}

Status JobStore::AcknowledgeCancel(const std::string& id, const std::string& worker) {
  return Finish(id, worker, JobState::kCancelled, "error", std::nullopt);
}

Status JobStore::Release(const std::string& id, const std::string& worker) {
  Statement s = db_.Prepare(
      "UPDATE jobs SET state = 'queued', attempts = attempts - 1, lease_owner = NULL, "
      "lease_expires_at = NULL WHERE id = ? AND state = 'running' AND lease_owner = ?");
  s.Bind(1, id).Bind(2, worker);
  HANDKIN_RETURN_IF_ERROR(s.Run());
  if (db_.Changes() == 0) return LeaseLost(id, worker);
  return Status::Ok();
}

StatusOr<Job> JobStore::Cancel(const std::string& id) {
  {
    WriteTransaction tx(db_);
    HANDKIN_RETURN_IF_ERROR(tx.status());
    HANDKIN_ASSIGN_OR_RETURN(const Job job, Get(id));
    if (job.finished()) {
      return FailedPreconditionError("job-finished",
                                     fmt::format("job {} has already {}", id, NameOf(job.state)));
    }
    // A queued job ends at once; a running one is told to stop at its next heartbeat.
    Statement s = db_.Prepare(
        "UPDATE jobs SET cancel_requested = 1, "
        "state = CASE state WHEN 'queued' THEN 'cancelled' ELSE state END, "
        "finished_at = CASE state WHEN 'queued' THEN ?1 ELSE finished_at END WHERE id = ?2");
    s.Bind(1, clock_()).Bind(2, id);
    HANDKIN_RETURN_IF_ERROR(s.Run());
    HANDKIN_RETURN_IF_ERROR(tx.Commit());
  }
  return Get(id);
}

StatusOr<std::optional<Job>> JobStore::JobNamedBy(Statement& s) {
  HANDKIN_ASSIGN_OR_RETURN(const bool found, s.Step());
  if (!found) return std::optional<Job>();
  const std::string id = s.Text(0);
  s.Reset();
  HANDKIN_ASSIGN_OR_RETURN(Job job, Get(id));
  return std::optional<Job>(std::move(job));
}

StatusOr<std::optional<Job>> JobStore::FirstActive(JobKind kind, const std::string& hand_id) {
  Statement s = db_.Prepare(
      "SELECT id FROM jobs WHERE kind = ? AND hand_id = ? AND state IN ('queued', 'running') "
      "ORDER BY created_at LIMIT 1");
  s.Bind(1, NameOf(kind)).Bind(2, hand_id);
  return JobNamedBy(s);
}

StatusOr<bool> JobStore::IsQueued(JobKind kind, const std::string& hand_id, std::string_view param,
                                  const std::string& value) {
  Statement s = db_.Prepare(
      "SELECT 1 FROM jobs WHERE kind = ? AND state = 'queued' AND hand_id = ? AND "
      "json_extract(params, '$.' || ?) = ?");
  s.Bind(1, NameOf(kind)).Bind(2, hand_id).Bind(3, param).Bind(4, value);
  return s.Step();
}

StatusOr<bool> JobStore::AnyActive(std::initializer_list<JobKind> kinds) {
  for (JobKind kind : kinds) {
    Statement s =
        db_.Prepare("SELECT 1 FROM jobs WHERE kind = ? AND state IN ('queued', 'running') LIMIT 1");
    s.Bind(1, NameOf(kind));
    HANDKIN_ASSIGN_OR_RETURN(const bool active, s.Step());
    if (active) return true;
  }
  return false;
}

StatusOr<bool> JobStore::AnyQueued(JobKind kind, const std::string& hand_id) {
  Statement s =
      db_.Prepare("SELECT 1 FROM jobs WHERE kind = ? AND hand_id = ? AND state = 'queued' LIMIT 1");
  s.Bind(1, NameOf(kind)).Bind(2, hand_id);
  return s.Step();
}

StatusOr<std::optional<Job>> JobStore::LatestSucceeded(JobKind kind, const std::string& hand_id) {
  Statement s = db_.Prepare(
      "SELECT id FROM jobs WHERE hand_id = ? AND kind = ? AND state = 'succeeded' "
      "ORDER BY finished_at DESC LIMIT 1");
  s.Bind(1, hand_id).Bind(2, NameOf(kind));
  return JobNamedBy(s);
}

StatusOr<std::optional<std::string>> JobStore::LatestSucceededParam(JobKind kind,
                                                                    const std::string& hand_id,
                                                                    std::string_view param) {
  Statement s = db_.Prepare(
      "SELECT json_extract(params, '$.' || ?) FROM jobs WHERE hand_id = ? AND kind = ? AND "
      "state = 'succeeded' ORDER BY finished_at DESC LIMIT 1");
  s.Bind(1, param).Bind(2, hand_id).Bind(3, NameOf(kind));
  HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
  if (row && !s.IsNull(0)) return std::optional<std::string>(s.Text(0));
  return std::optional<std::string>();
}

}  // namespace handkin
