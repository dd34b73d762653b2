// The files table and the content-addressed directory it describes (DATA/files/<sha256>): the
// stored bytes of every label map, image and marker file, shared by content. The store owns
// making a file durable (synced, renamed into place, its directory synced), its hash, and the
// reference counting that removes a file when no posture or recording refers to it any more.
//
// Callers hold the backend's files lock and a write transaction around Keep and
// DropUnreferenced, so that a collection never sees a file between its rename and its row.
#pragma once

#include <string>
#include <vector>

#include "core/util/status.h"
#include "server/store/database.h"

namespace handkin {

class FileStore {
 public:
  FileStore(Database& db, std::string data_dir) : db_(db), data_dir_(std::move(data_dir)) {}

  // Where the bytes of `sha256` are kept in a data directory.
  static std::string PathIn(const std::string& data_dir, const std::string& sha256) {
    return data_dir + "/files/" + sha256;
  }
  std::string PathOf(const std::string& sha256) const { return PathIn(data_dir_, sha256); }

  // The file's bytes on disk (fsync), before any lock is taken.
  static Status Sync(const std::string& path);
  // The SHA-256 of a file, as lower-case hex.
  static std::string HashOf(const std::string& path);

  // Moves a synced temporary file to its content address (or drops it if those bytes are
  // stored already) and records it.
  Status Keep(const std::string& temp_path, const std::string& sha256, int64_t size, double now);
  StatusOr<bool> IsRecorded(const std::string& sha256);
  // Deletes the rows of files nothing refers to and returns their hashes; the caller removes
  // the bytes (RemoveBytes) once its transaction has committed.
  StatusOr<std::vector<std::string>> DropUnreferenced();
  // Removes stored files and the point sets extracted from them (named by their hashes).
  void RemoveBytes(const std::vector<std::string>& sha256s) const;
  // Removes files in files/ that have no row (left by a crash between rename and commit).
  Status RemoveUnrecorded();

 private:
  Database& db_;
  std::string data_dir_;
};

}  // namespace handkin
