#include "server/store/executor_task_store.h"

namespace handkin {

StatusOr<std::vector<ExecutorTask>> ExecutorTaskStore::OfJob(const std::string& job) {
  Statement s = db_.Prepare(
      "SELECT task, posture, inputs_key, external_id, attempts, state FROM executor_tasks "
      "WHERE job_id = ? ORDER BY task");
  s.Bind(1, job);
  std::vector<ExecutorTask> out;
  while (true) {
    HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) break;
    out.push_back({s.Int(0), s.Text(1), s.Text(2), s.OptionalText(3), s.Int(4), s.Text(5)});
  }
  return out;
}

Status ExecutorTaskStore::Insert(const std::string& job, const std::vector<ExecutorTask>& tasks,
                                 double now) {
  for (const ExecutorTask& t : tasks) {
    Statement s = db_.Prepare(
        "INSERT INTO executor_tasks (job_id, task, posture, inputs_key, state, updated_at) "
        "VALUES (?, ?, ?, ?, 'pending', ?)");
    s.Bind(1, job).Bind(2, t.task).Bind(3, t.posture).Bind(4, t.inputs_key).Bind(5, now);
    HANDKIN_RETURN_IF_ERROR(s.Run());
  }
  return Status::Ok();
}

Status ExecutorTaskStore::MarkSubmitted(const std::string& job, const std::vector<int64_t>& tasks,
                                        const std::string& external_id, double now) {
  for (const int64_t task : tasks) {
    Statement s = db_.Prepare(
        "UPDATE executor_tasks SET state = 'submitted', external_id = ?, attempts = attempts + 1, "
        "updated_at = ? WHERE job_id = ? AND task = ?");
    s.Bind(1, external_id).Bind(2, now).Bind(3, job).Bind(4, task);
    HANDKIN_RETURN_IF_ERROR(s.Run());
  }
  return Status::Ok();
}

Status ExecutorTaskStore::SetState(const std::string& job, int64_t task, const std::string& state,
                                   double now) {
  Statement s = db_.Prepare(
      "UPDATE executor_tasks SET state = ?, updated_at = ? WHERE job_id = ? AND task = ?");
  s.Bind(1, state).Bind(2, now).Bind(3, job).Bind(4, task);
  return s.Run();
}

}  // namespace handkin
