// The service's domain records: what the stores (server/store/, one per table) read and write,
// what the Backend (api/backend.h) takes and returns, and what the API's codecs
// (api/json/record_json.h) encode. JSON appears only where a record holds a document (a
// pose, a model, a posture's ingest summary, a job's parameters and result): those stay text
// here and are decoded by core/io's codecs where they are used.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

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
  // The label specification every posture upload that gives none uses ("MC1:101,...;
  // other=background"), and the label table it came from with its matches (JSON).
  std::optional<std::string> label_spec;
  std::optional<std::string> label_table;
};

struct NewHand {
  std::string owner_id;
  std::string name;
  std::string description;
  std::optional<std::string> reference_posture;
  std::optional<std::string> label_spec;  // LabelSpec text, as the upload's labels=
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
  std::optional<FileRef> propagated;  // made by registration from the image alone (no labels)
  std::optional<std::string> label_mapping;  // as normalised at upload ("MC1:1,...")
  bool labels_follow_hand = true;            // read with the hand's labels (no labels=/other=)
  std::optional<std::string> ingest_job;     // its latest ingest job (read, not stored)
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

enum class JobState { kQueued, kRunning, kSucceeded, kFailed, kCancelled };
std::string_view NameOf(JobState state);
std::optional<JobState> JobStateFromName(std::string_view name);

// What a job does; each kind's runner is in server/service/jobs/. The store keeps the kind as
// its name (a row may name a kind this server does not know: it fails as "job-kind-unknown").
enum class JobKind { kIngest, kRegistration, kFit };
std::string_view NameOf(JobKind kind);  // "ingest", "registration", "fit"
std::optional<JobKind> JobKindFromName(std::string_view name);

struct Job {
  std::string id;
  std::string kind;  // NameOf(JobKind) for the kinds this server knows
  std::optional<std::string> owner_id, hand_id;
  std::string params = "{}";  // JSON
  JobState state = JobState::kQueued;
  bool cancel_requested = false;
  int64_t progress_done = 0, progress_total = 0;
  std::string message;
  int attempts = 0, max_attempts = 3;
  std::optional<std::string> lease_owner;
  std::optional<double> lease_expires_at;
  std::optional<std::string> error, result;  // JSON
  double created_at = 0;
  std::optional<double> started_at, finished_at;

  bool finished() const {
    return state == JobState::kSucceeded || state == JobState::kFailed ||
           state == JobState::kCancelled;
  }
};

struct NewJob {
  std::string kind;
  std::optional<std::string> owner_id, hand_id;
  std::string params = "{}";
  int max_attempts = 3;
};

}  // namespace handkin
