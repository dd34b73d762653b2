// Stored models, decoded once: a model document is parsed and checked (ModelFromJson) the
// first time it is used and kept, so that forward kinematics (POST /v1/models/{id}/pose, a
// page moving a slider calls it many times a second), the report and the comparison do not
// decode it per request. A fit job run again writes its row again (same id, same creation
// time): an entry is used only while the row's document is the one it was decoded from, so
// a rewritten row is decoded afresh. Bounded; safe from any thread.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>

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
  struct Entry {
    std::string document;  // what was decoded
    std::shared_ptr<const Model> model;
    uint64_t last_use = 0;
  };
  const size_t capacity_;
  std::mutex mutex_;
  std::map<std::string, Entry> entries_;  // by model id
  uint64_t clock_ = 0;
};

}  // namespace handkin
