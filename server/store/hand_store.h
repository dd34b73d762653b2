// The hands table. A hand another user owns reads as missing (kNotFound "hand-not-found"), so
// nobody learns what others have; administrators see every hand.
#pragma once

#include <vector>

#include "api/records.h"
#include "core/util/status.h"
#include "server/store/database.h"

namespace handkin {

class HandStore {
 public:
  explicit HandStore(Database& db) : db_(db) {}

  // A new hand with a fresh id, created now.
  StatusOr<Hand> Create(const NewHand& hand);
  StatusOr<Hand> Visible(const std::string& id, const Viewer& viewer);
  // The viewer's hands, oldest first; up to `limit` from `offset`.
  StatusOr<std::vector<Hand>> ListVisible(const Viewer& viewer, int limit, int64_t offset);
  // Sets (or, with nullopt, clears) the hand's label specification and label table.
  Status SetLabels(const std::string& id, const std::optional<std::string>& spec,
                   const std::optional<std::string>& table);
  // Deletes the hand; its postures, poses, models and recording go with it (ON DELETE CASCADE).
  Status Delete(const std::string& id);
  // The hand's reference posture as set on the hand (kNotFound when there is no such hand).
  StatusOr<std::optional<std::string>> ReferencePosture(const std::string& id);

 private:
  Database& db_;
};

}  // namespace handkin
