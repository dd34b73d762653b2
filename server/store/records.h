// The rows of the service's tables as typed records: what the stores (one per table, in this
// folder) read and write, and what the backend works with. JSON appears only where a column
// holds a document (a pose, a model, a posture's ingest summary): those stay text here and are
// decoded by core/io's codecs where they are used.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace handkin {

// Who may see a row: its owner, or an administrator.
struct Viewer {
  std::string id;
  bool is_admin = false;
};

struct Hand {
  std::string id;
  std::string owner_id;
  std::string name;
  std::string description;
  std::optional<std::string> reference_posture;
  double created_at = 0;  // Unix seconds
};

struct NewHand {
  std::string owner_id;
  std::string name;
  std::string description;
  std::optional<std::string> reference_posture;
};

// A stored file, named by its content.
struct FileRef {
  std::string sha256;
  int64_t size_bytes = 0;
};

struct Posture {
  std::string hand_id;
  std::string name;
  std::optional<FileRef> labels, image;
  std::optional<std::string> label_mapping;  // as normalised at upload ("MC1:1,...")
  std::string ingest = "{}";                 // JSON: grid, bones, problems, points
  int64_t registered_bones = 0;              // pose rows of this posture
  double updated_at = 0;
};

// One pose row: a registration's estimate (or a person's review of it) of one bone.
struct PoseRow {
  std::string posture;
  std::string bone;
  std::string document;  // JSON, core/io/pose_json.h
};

struct ModelRow {
  std::string id;  // the fit job's id
  std::string hand_id;
  std::string job_id;
  std::string request;   // JSON: the fit request as stored with its job
  std::string document;  // JSON, core/io/model_json.h
  double created_at = 0;
};

struct MocapRow {
  std::string hand_id;
  std::string sha256;  // the marker file
  std::string format;  // "trc" or "csv"
  std::string params;  // JSON: the request's options
  std::string result;  // JSON: segments, postures, poses
  double created_at = 0;
};

}  // namespace handkin
