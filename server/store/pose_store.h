// The poses table: one row per (hand, posture, bone), its document the pose JSON of
// core/io/pose_json.h. Registration replaces rows (a job that runs twice leaves one).
#pragma once

#include <string>
#include <vector>

#include "api/records.h"
#include "core/registration/pose_record.h"
#include "core/util/status.h"
#include "server/store/database.h"

namespace handkin {

class PoseStore {
 public:
  explicit PoseStore(Database& db) : db_(db) {}

  // By posture, then bone; up to `limit` from `offset` (limit < 0: all).
  StatusOr<std::vector<PoseRow>> List(const std::string& hand, int limit = -1, int64_t offset = 0);
  // Every pose of the hand decoded (core/io/pose_json.h), by posture then bone. A stored
  // document that does not read back (written by another version, damaged) is left out and
  // named in `unreadable` ("posture/bone: why"): a summary of many poses is not refused for one.
  StatusOr<std::vector<PoseRecord>> ListRecords(const std::string& hand,
                                                std::vector<std::string>& unreadable);
  // kNotFound "pose-not-found".
  StatusOr<PoseRow> Get(const std::string& hand, const std::string& posture,
                        const std::string& bone);
  // Inserts or replaces the row, recording the job that wrote it.
  Status Put(const std::string& hand, const PoseRow& pose, const std::string& job, double now);
  // Replaces an existing row's document (a person's review).
  Status Update(const std::string& hand, const PoseRow& pose, double now);
  StatusOr<int64_t> CountInPosture(const std::string& hand, const std::string& posture);
  // One posture's poses, by bone.
  StatusOr<std::vector<PoseRow>> ListInPosture(const std::string& hand, const std::string& posture);
  // Removes the posture's poses (its files changed: they describe what is gone).
  Status DeleteInPosture(const std::string& hand, const std::string& posture);
  // Removes every pose of the hand (the reference they are relative to changed).
  Status DeleteAll(const std::string& hand);
  StatusOr<bool> Any(const std::string& hand);
  // The reference postures the hand's poses are relative to (from the registration jobs that
  // wrote them): one, or none without poses.
  StatusOr<std::vector<std::string>> References(const std::string& hand);

 private:
  Database& db_;
};

}  // namespace handkin
