#include "server/store/executor_task_store.h"

namespace handkin {

StatusOr<std::vector<ExecutorTask>> ExecutorTaskStore::OfJob(const std::string& job) {
  Statement s = db_.Prepare(
      "SELECT task, posture, inputs_key, bones, external_id, attempts, state FROM executor_tasks "
      "WHERE job_id = ? ORDER BY task");
  s.Bind(1, job);
  std::vector<ExecutorTask> out;
  while (true) {
    HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) break;
    out.push_back(
        {s.Int(0), s.Text(1), s.Text(2), s.Text(3), s.OptionalText(4), s.Int(5), s.Text(6)});
  }
  return out;
}

Status ExecutorTaskStore::Insert(const std::string& job, const std::vector<ExecutorTask>& tasks,
                                 double now) {
  for (const ExecutorTask& t : tasks) {
    Statement s = db_.Prepare(
        "INSERT INTO executor_tasks (job_id, task, posture, inputs_key, bones, state, updated_at) "
        "VALUES (?, ?, ?, ?, ?, 'pending', ?)");
    s.Bind(1, job).Bind(2, t.task).Bind(3, t.posture).Bind(4, t.inputs_key).Bind(5, t.bones);
    s.Bind(6, now);
    HANDKIN_RETURN_IF_ERROR(s.Run());
  }
  return Status::Ok();
}

Status ExecutorTaskStore::MarkSubmitted(const std::string& job, const std::vector<int64_t>& tasks,
                                        const std::string& external_id, double now) {
  for (const int64_t task : tasks) {
    Statement s = db_.Prepare(
        "UPDATE executor_tasks SET state = 'submitted', external_id = ?, attempts = attempts + 1, "
        "updated_at = ? WHERE job_id = ? AND task = ? AND state = 'pending'");
    s.Bind(1, external_id).Bind(2, now).Bind(3, job).Bind(4, task);
    HANDKIN_RETURN_IF_ERROR(s.Run());
  }
  return Status::Ok();
}

Status ExecutorTaskStore::MarkPending(const std::string& job, const std::vector<int64_t>& tasks,
                                      double now) {
  for (const int64_t task : tasks) {
    Statement s = db_.Prepare(
        "UPDATE executor_tasks SET state = 'pending', updated_at = ? WHERE job_id = ? AND task = "
        "?");
    s.Bind(1, now).Bind(2, job).Bind(3, task);
    HANDKIN_RETURN_IF_ERROR(s.Run());
  }
  return Status::Ok();
}

StatusOr<std::vector<AbandonedTasks>> ExecutorTaskStore::Abandoned(int limit) {
  Statement s = db_.Prepare(
      "SELECT DISTINCT t.job_id, j.state FROM executor_tasks t JOIN jobs j ON j.id = t.job_id "
      "WHERE j.state IN ('succeeded', 'failed', 'cancelled') AND t.state IN ('pending', "
      "'submitted') "
      "ORDER BY t.job_id LIMIT ?");
  s.Bind(1, limit);
  std::vector<AbandonedTasks> out;
  while (true) {
    HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) break;
    out.push_back({s.Text(0), s.Text(1)});
  }
  return out;
}

Status ExecutorTaskStore::MarkAbandoned(const std::string& job, double now) {
  Statement s = db_.Prepare(
      "UPDATE executor_tasks SET state = 'abandoned', updated_at = ? "
      "WHERE job_id = ? AND state IN ('pending', 'submitted')");
  s.Bind(1, now).Bind(2, job);
  return s.Run();
}

Status ExecutorTaskStore::SetState(const std::string& job, int64_t task, const std::string& state,
                                   double now) {
  Statement s = db_.Prepare(
      "UPDATE executor_tasks SET state = ?, updated_at = ? "
      "WHERE job_id = ? AND task = ? AND state IN ('pending', 'submitted')");
  s.Bind(1, state).Bind(2, now).Bind(3, job).Bind(4, task);
  return s.Run();
}

}  // namespace handkin
