#include "server/service/model_cache.h"

#include <algorithm>

#include "core/io/json_parse.h"
#include "core/io/model_json.h"

namespace handkin {

StatusOr<std::shared_ptr<const Model>> ModelCache::Decode(const ModelRow& row) {
  {
    std::lock_guard lock(mutex_);
    if (const auto it = entries_.find(row.id);
        it != entries_.end() && it->second.document == row.document) {
      it->second.last_use = ++clock_;
      return it->second.model;
    }
  }
  // Decoded outside the lock: two first requests may both decode; either result is the same.
  HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json document, ParseJson(row.document));
  HANDKIN_ASSIGN_OR_RETURN(Model model, ModelFromJson(document));
  auto decoded = std::make_shared<const Model>(std::move(model));
  if (capacity_ == 0) return decoded;
  std::lock_guard lock(mutex_);
  if (!entries_.count(row.id) && entries_.size() >= capacity_) {
    const auto oldest = std::min_element(
        entries_.begin(), entries_.end(),
        [](const auto& a, const auto& b) { return a.second.last_use < b.second.last_use; });
    entries_.erase(oldest);
  }
  entries_[row.id] = {row.document, decoded, ++clock_};
  return decoded;
}

}  // namespace handkin
