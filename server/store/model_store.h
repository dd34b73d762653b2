// The models table: one model per fit job (its id is the job's), its document the model JSON
// of core/io/model_json.h.
#pragma once

#include "api/records.h"
#include "core/util/status.h"
#include "server/store/database.h"

namespace handkin {

class ModelStore {
 public:
  explicit ModelStore(Database& db) : db_(db) {}

  // kNotFound "model-not-found".
  StatusOr<ModelRow> Get(const std::string& id);
  StatusOr<bool> Exists(const std::string& id);
  // Inserts the model, or replaces the document of one the same job wrote before.
  Status Put(const ModelRow& model);

 private:
  Database& db_;
};

}  // namespace handkin
