#include "server/service/model_cache.h"

#include <algorithm>

#include "core/io/json_parse.h"
#include "core/io/model_json.h"

namespace handkin {

StatusOr<std::shared_ptr<const Model>> ModelCache::Decode(const ModelRow& row) {
  const Key key{row.id, row.created_at};
  {
    std::lock_guard lock(mutex_);
    if (const auto it = entries_.find(key); it != entries_.end()) {
      it->second.first = ++clock_;
      return it->second.second;
    }
  }
  // Decoded outside the lock: two first requests may both decode; either result is the same.
  HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json document, ParseJson(row.document));
  HANDKIN_ASSIGN_OR_RETURN(Model model, ModelFromJson(document));
  auto decoded = std::make_shared<const Model>(std::move(model));
  std::lock_guard lock(mutex_);
  if (entries_.size() >= capacity_) {
    const auto oldest = std::min_element(
        entries_.begin(), entries_.end(),
        [](const auto& a, const auto& b) { return a.second.first < b.second.first; });
    entries_.erase(oldest);
  }
  entries_[key] = {++clock_, decoded};
  return decoded;
}

}  // namespace handkin
