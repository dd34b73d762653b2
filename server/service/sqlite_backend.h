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

#include <memory>
#include <string>

#include "api/backend.h"
#include "server/store/database.h"

namespace handkin {

struct BackendOptions {
  // Uploads up to this size are read whole at once, so that every problem (truncation,
  // fractional or unknown labels, missing bones) is a 4xx on the upload itself. Larger ones
  // are checked by their header only (format, dimensions, orientation, grid), so memory stays
  // bounded whatever their size; the rest shows when the registration reads them.
  int64_t full_validation_limit_bytes = int64_t{2} << 30;
};

// The reference posture of the hand's latest successful registration, if any.
StatusOr<std::optional<std::string>> LatestReferencePosture(Database& db, const std::string& hand);

class SqliteBackend : public api::Backend {
 public:
  // Creates the directory layout and the database (applying migrations).
  static StatusOr<std::unique_ptr<SqliteBackend>> Open(const std::string& data_dir,
                                                       BackendOptions options = {});

  std::string TempDir() const { return data_dir_ + "/tmp"; }
  std::string FilePath(const std::string& sha256) const { return data_dir_ + "/files/" + sha256; }
  const std::string& data_dir() const { return data_dir_; }
  std::string DatabasePath() const { return data_dir_ + "/handkin.db"; }
  // This thread's connection.
  StatusOr<Database*> Db();

  StatusOr<api::Principal> Authenticate(const std::string& token) override;
  StatusOr<nlohmann::json> CreateHand(const api::Principal& who,
                                      const nlohmann::json& body) override;
  StatusOr<nlohmann::json> ListHands(const api::Principal& who, const api::Page& page) override;
  StatusOr<nlohmann::json> GetHand(const api::Principal& who, const std::string& hand) override;
  Status DeleteHand(const api::Principal& who, const std::string& hand) override;
  StatusOr<nlohmann::json> PutPostureFile(const api::Principal& who, const std::string& hand,
                                          const std::string& posture, const std::string& kind,
                                          const api::Upload& upload,
                                          const std::optional<std::string>& labels) override;
  StatusOr<nlohmann::json> ListPostures(const api::Principal& who, const std::string& hand,
                                        const api::Page& page) override;
  StatusOr<nlohmann::json> GetPosture(const api::Principal& who, const std::string& hand,
                                      const std::string& posture) override;
  StatusOr<nlohmann::json> StartRegistration(const api::Principal& who, const std::string& hand,
                                             const nlohmann::json& body) override;
  StatusOr<nlohmann::json> ListPoses(const api::Principal& who, const std::string& hand,
                                     const api::Page& page) override;
  StatusOr<nlohmann::json> ReviewPose(const api::Principal& who, const std::string& hand,
                                      const std::string& posture, const std::string& bone,
                                      const nlohmann::json& review) override;
  StatusOr<nlohmann::json> StartFit(const api::Principal& who, const std::string& hand,
                                    const nlohmann::json& body) override;
  StatusOr<nlohmann::json> GetModel(const api::Principal& who, const std::string& model) override;
  StatusOr<nlohmann::json> PutMocap(const api::Principal& who, const std::string& hand,
                                    const api::Upload& upload, const SegmentPoseOptions& options,
                                    const nlohmann::json& params) override;
  StatusOr<nlohmann::json> GetMocap(const api::Principal& who, const std::string& hand) override;
  StatusOr<std::string> OsimBundleFile(const api::Principal& who,
                                       const std::string& model) override;
  StatusOr<nlohmann::json> GetJob(const api::Principal& who, const std::string& job) override;
  StatusOr<nlohmann::json> CancelJob(const api::Principal& who, const std::string& job) override;

 private:
  SqliteBackend(std::string data_dir, BackendOptions options)
      : data_dir_(std::move(data_dir)), options_(options) {}
  // The hand's row if `who` may see it (its owner, or an admin); kNotFound otherwise.
  StatusOr<nlohmann::json> VisibleHand(Database& db, const api::Principal& who,
                                       const std::string& hand);
  std::string data_dir_;
  BackendOptions options_;
};

}  // namespace handkin
