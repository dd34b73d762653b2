// The mocap table: a hand's one motion capture recording (its marker file in the file store)
// with the segment poses computed from it at upload.
#pragma once

#include "api/records.h"
#include "core/util/status.h"
#include "server/store/database.h"

namespace handkin {

class MocapStore {
 public:
  explicit MocapStore(Database& db) : db_(db) {}

  // kNotFound "mocap-not-found".
  StatusOr<MocapRow> Get(const std::string& hand);
  StatusOr<bool> Exists(const std::string& hand);
  // Replaces the hand's recording.
  Status Put(const MocapRow& mocap);

 private:
  Database& db_;
};

}  // namespace handkin
