#include "server/store/model_store.h"

#include <fmt/format.h>

namespace handkin {

StatusOr<ModelRow> ModelStore::Get(const std::string& id) {
  Statement s = db_.Prepare(
      "SELECT id, hand_id, job_id, request, model, created_at FROM models WHERE id = ?");
  s.Bind(1, id);
  HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
  if (!row) return NotFoundError("model-not-found", fmt::format("no model {}", id));
  return ModelRow{s.Text(0), s.Text(1), s.Text(2), s.Text(3), s.Text(4), s.Real(5)};
}

StatusOr<bool> ModelStore::Exists(const std::string& id) {
  Statement s = db_.Prepare("SELECT 1 FROM models WHERE id = ?");
  s.Bind(1, id);
  return s.Step();
}

Status ModelStore::Put(const ModelRow& model) {
  Statement s = db_.Prepare(
      "INSERT INTO models (id, hand_id, job_id, request, model, created_at) "
      "VALUES (?, ?, ?, ?, ?, ?) ON CONFLICT (id) DO UPDATE SET model = excluded.model");
  s.Bind(1, model.id).Bind(2, model.hand_id).Bind(3, model.job_id).Bind(4, model.request);
  s.Bind(5, model.document).Bind(6, model.created_at);
  return s.Run();
}

}  // namespace handkin
