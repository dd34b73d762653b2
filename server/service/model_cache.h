// Stored models, decoded once: a model document is parsed and checked (ModelFromJson) the
// first time it is used and kept, so that forward kinematics (POST /v1/models/{id}/pose, a
// page moving a slider calls it many times a second), the report and the comparison do not
// decode it per request. A model row is written once per fit job (a job run again writes its
// row again): entries are keyed by the row's id and creation time, so a rewritten row is
// decoded afresh. Bounded; safe from any thread.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include "api/records.h"
#include "core/fitting/model.h"
#include "core/util/status.h"

namespace handkin {

class ModelCache {
 public:
  explicit ModelCache(size_t capacity = 64) : capacity_(capacity) {}

  // The row's model, decoded now or before. kInvalidArgument "model-invalid" for a stored
  // document of another shape (not kept).
  StatusOr<std::shared_ptr<const Model>> Decode(const ModelRow& row);

 private:
  using Key = std::pair<std::string, double>;  // id, created_at
  const size_t capacity_;
  std::mutex mutex_;
  std::map<Key, std::pair<uint64_t, std::shared_ptr<const Model>>> entries_;  // last use, model
  uint64_t clock_ = 0;
};

}  // namespace handkin
