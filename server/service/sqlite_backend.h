// The service's Backend (api/backend.h): hands, postures and poses in SQLite, uploaded files
// under the data directory by content hash, registration and fitting as jobs (JobStore) that
// the workers (server/service/workers.h) run.
//
// Data directory layout:
//   handkin.db            the SQLite database (WAL)
//   files/<sha256>        every uploaded volume, once
//   points/<...>.pts      bone point sets extracted by ingest jobs (point_store.h)
//   tmp/                  uploads being received (renamed into files/ when complete)
//
// Each thread that calls in gets its own SQLite connection.
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "api/backend.h"
#include "core/volume/volume.h"
#include "server/service/model_cache.h"
#include "server/store/database.h"
#include "server/store/file_store.h"

namespace handkin {

struct BackendOptions {
  // Uploads up to this size are read whole at once, so that every problem (truncation,
  // fractional or unknown labels, missing bones) is a 4xx on the upload itself. Larger ones
  // are checked by their header only (format, dimensions, orientation, grid), so memory stays
  // bounded whatever their size; the rest shows when the registration reads them.
  int64_t full_validation_limit_bytes = int64_t{2} << 30;
  // The memory budget of one uploaded volume (VolumeLimits::max_bytes), checked on its header.
  int64_t max_volume_bytes = int64_t{4096} << 20;
};

// The reference posture of the hand's latest successful registration, if any.
StatusOr<std::optional<std::string>> LatestReferencePosture(Database& db, const std::string& hand);

class SqliteBackend : public api::Backend {
 public:
  // Creates the directory layout and the database (applying migrations).
  static StatusOr<std::unique_ptr<SqliteBackend>> Open(const std::string& data_dir,
                                                       BackendOptions options = {});

  std::string TempDir() const { return data_dir_ + "/tmp"; }
  std::string FilePath(const std::string& sha256) const {
    return FileStore::PathIn(data_dir_, sha256);
  }
  const std::string& data_dir() const { return data_dir_; }
  std::string DatabasePath() const { return data_dir_ + "/handkin.db"; }
  // This thread's connection.
  StatusOr<Database*> Db();
  // The file store of this data directory, on `db`.
  FileStore Files(Database& db) const;
  // Held from a file's rename into files/ (FileStore::Keep) to its row's commit; taken before
  // the write transaction.
  std::unique_lock<std::mutex> LockFiles() { return std::unique_lock(files_mutex_); }
  // Deletes the files no posture or recording refers to any more (with their point sets),
  // unless an ingest or registration is queued or running (they read files they resolved
  // when they started): the workers call it when idle.
  Status CollectGarbage();
  // How every stored volume is read: it came from a client.
  VolumeLimits UploadLimits() const { return VolumeLimits::ForUploads(options_.max_volume_bytes); }

  StatusOr<api::Principal> Authenticate(const std::string& token) override;
  StatusOr<Hand> CreateHand(const api::Principal& who, const NewHand& hand) override;
  StatusOr<api::Paged<Hand>> ListHands(const api::Principal& who, const api::Page& page) override;
  StatusOr<Hand> GetHand(const api::Principal& who, const std::string& hand) override;
  Status DeleteHand(const api::Principal& who, const std::string& hand) override;
  StatusOr<Posture> PutPostureFile(const api::Principal& who, const std::string& hand,
                                   const std::string& posture, const std::string& kind,
                                   const api::Upload& upload,
                                   const std::optional<std::string>& labels) override;
  StatusOr<Posture> PutPostureFiles(const api::Principal& who, const std::string& hand,
                                    const std::string& posture,
                                    const std::vector<api::PostureUpload>& files,
                                    const std::optional<std::string>& labels) override;
  StatusOr<api::Paged<Posture>> ListPostures(const api::Principal& who, const std::string& hand,
                                             const api::Page& page) override;
  StatusOr<Posture> GetPosture(const api::Principal& who, const std::string& hand,
                               const std::string& posture) override;
  StatusOr<std::string> PostureLabelsFile(const api::Principal& who, const std::string& hand,
                                          const std::string& posture, bool propagated) override;
  StatusOr<Job> StartRegistration(const api::Principal& who, const std::string& hand,
                                  const nlohmann::json& body) override;
  StatusOr<api::Paged<nlohmann::json>> ListPoses(const api::Principal& who, const std::string& hand,
                                                 const api::Page& page) override;
  StatusOr<nlohmann::json> ReviewPose(const api::Principal& who, const std::string& hand,
                                      const std::string& posture, const std::string& bone,
                                      const PoseReview& review) override;
  StatusOr<nlohmann::json> SetLabelTable(const api::Principal& who, const std::string& hand,
                                         const std::optional<api::Upload>& table) override;
  StatusOr<nlohmann::json> SetLabelMapping(const api::Principal& who, const std::string& hand,
                                           const std::optional<std::string>& mapping) override;
  StatusOr<Job> StartFit(const api::Principal& who, const std::string& hand,
                         const nlohmann::json& body) override;
  StatusOr<nlohmann::json> GetModel(const api::Principal& who, const std::string& model) override;
  StatusOr<nlohmann::json> PoseModel(const api::Principal& who, const std::string& model,
                                     const nlohmann::json& request) override;
  StatusOr<Report> GetReport(const api::Principal& who, const std::string& model,
                             const std::optional<std::string>& mocap_model) override;
  StatusOr<Comparison> GetComparison(const api::Principal& who, const std::string& model,
                                     const std::string& mocap_model) override;
  StatusOr<nlohmann::json> PutMocap(const api::Principal& who, const std::string& hand,
                                    const api::Upload& upload, const SegmentPoseOptions& options,
                                    const nlohmann::json& params) override;
  StatusOr<nlohmann::json> GetMocap(const api::Principal& who, const std::string& hand) override;
  StatusOr<std::string> OsimBundleFile(const api::Principal& who,
                                       const std::string& model) override;
  StatusOr<std::string> ModelMeshesFile(const api::Principal& who,
                                        const std::string& model) override;
  StatusOr<std::string> ReportFigure(const api::Principal& who, const std::string& model) override;
  StatusOr<Job> GetJob(const api::Principal& who, const std::string& job) override;
  StatusOr<Job> CancelJob(const api::Principal& who, const std::string& job) override;

 private:
  // The file at `path` (under exports/), made by `make` (its bytes) if it is not there yet,
  // one at a time; a failure is kept beside it (path.failed) and answered from there.
  StatusOr<std::string> MadeOnce(const std::string& path,
                                 const std::function<StatusOr<std::string>()>& make);
  SqliteBackend(std::string data_dir, BackendOptions options)
      : data_dir_(std::move(data_dir)), options_(options) {}
  // An uploaded volume, read and checked as the pipeline will read it; not yet stored.
  struct CheckedVolume {
    std::string kind;  // "labels" or "image"
    std::string path;  // the temporary file
    int64_t size = 0;
    std::string sha256;
    Grid grid;
    std::optional<std::string> mapping_text;
    // Set when the mapping came from the hand's label table: the hand's spec it was read
    // with (empty: none), checked again when the file is stored.
    std::optional<std::string> hand_spec;
    bool follows_hand = true;  // labels only: read again when the hand's labels change
    nlohmann::json ingest = nlohmann::json::object();
  };
  // `labels`: the upload's label specification; `hand_spec`: the hand's.
  StatusOr<CheckedVolume> CheckPostureFile(const api::PostureUpload& file,
                                           const std::optional<std::string>& labels,
                                           const std::optional<std::string>& hand_spec);
  // Persists and records the files in one transaction, the grids of labels and image
  // checked against each other inside it.
  Status StoreCheckedVolumes(const api::Principal& who, const std::string& hand,
                             const std::string& posture, const std::vector<CheckedVolume>& files);
  // Makes `spec` the hand's labels (`table`: the matched table it came from, or null), reading
  // again the postures that follow the hand's labels: SetLabelTable's and SetLabelMapping's
  // common part. `before`: the hand as the caller found it visible.
  StatusOr<nlohmann::json> SetHandLabels(const api::Principal& who, const Hand& before,
                                         const LabelSpec& spec, const nlohmann::json& table);
  // The files no posture or recording refers to any more, their rows deleted (inside the
  // caller's transaction) unless an ingest or registration may still read them; the caller
  // removes their bytes (FileStore::RemoveBytes) after the commit.
  StatusOr<std::vector<std::string>> UnreferencedFiles(Database& db) const;
  // The principal's model row (kNotFound "model-not-found" for another's), and decoded (once:
  // models_).
  StatusOr<ModelRow> VisibleModelRow(const api::Principal& who, const std::string& model);
  StatusOr<std::shared_ptr<const Model>> VisibleModel(const api::Principal& who,
                                                      const std::string& model);
  // Bundles of models that are gone.
  void RemoveStaleExports(Database& db);
  // At start: files a crash left renamed into files/ without their row.
  Status RemoveUnrecordedFiles();
  std::string data_dir_;
  BackendOptions options_;
  // Held from a file's rename into files/ to its row's commit, and from the collection of
  // unreferenced files to their removal.
  std::mutex files_mutex_;
  std::mutex exports_mutex_;  // MadeOnce's
  ModelCache models_;
};

}  // namespace handkin
