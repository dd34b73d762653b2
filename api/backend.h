// What the API's handlers need from the rest of the service: storage, jobs and files, behind
// one interface that server/ implements (with SQLite, the data directory and the workers).
// Every call is made on behalf of an authenticated principal; things that belong to another
// user read as kNotFound, so nobody learns what others have.
//
// Hands, postures and jobs cross this interface as typed records (api/records.h), which the
// routes encode (api/json/record_json.h), and so do a reviewed pose, a report and a comparison
// (core/io/pose_json.h, api/json/report_json.h); stored poses, models and recordings are
// served as the documents they are stored as, in docs/design.md's JSON shapes
// (docs/schemas/). Errors are Status values whose reason
// becomes the problem+json type.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "api/http.h"
#include "api/records.h"
#include "core/export/report.h"
#include "core/mocap/comparison.h"
#include "core/mocap/segment_poses.h"
#include "core/registration/pose_record.h"
#include "core/util/status.h"

namespace handkin::api {

// A file the server has streamed to disk (not yet owned by the store).
struct Upload {
  std::string path;
  int64_t size = 0;
  std::string sha256;
};

// One file of a posture: "labels" or "image".
struct PostureUpload {
  std::string kind;
  Upload upload;
};

struct Page {
  int size = 50;
  std::string token;  // opaque; empty for the first page
};

// One page of a list, and the token of the next (none on the last page).
template <typename T>
struct Paged {
  std::vector<T> items;
  std::optional<std::string> next_page_token;
};

class Backend {
 public:
  virtual ~Backend() = default;

  virtual StatusOr<Principal> Authenticate(const std::string& token) = 0;

  // The new hand's owner is `who` (hand.owner_id is ignored).
  virtual StatusOr<Hand> CreateHand(const Principal& who, const NewHand& hand) = 0;
  virtual StatusOr<Paged<Hand>> ListHands(const Principal& who, const Page& page) = 0;
  virtual StatusOr<Hand> GetHand(const Principal& who, const std::string& hand) = 0;
  virtual Status DeleteHand(const Principal& who, const std::string& hand) = 0;

  // `kind` is "labels" or "image"; `labels` an optional mapping ("MC1:1,PP1:2,...").
  virtual StatusOr<Posture> PutPostureFile(const Principal& who, const std::string& hand,
                                           const std::string& posture, const std::string& kind,
                                           const Upload& upload,
                                           const std::optional<std::string>& labels) = 0;
  // Several files of one posture (the web form's labels and image), all stored or none:
  // each is checked, and the pair against each other, before anything is kept.
  virtual StatusOr<Posture> PutPostureFiles(const Principal& who, const std::string& hand,
                                            const std::string& posture,
                                            const std::vector<PostureUpload>& files,
                                            const std::optional<std::string>& labels) = 0;
  virtual StatusOr<Paged<Posture>> ListPostures(const Principal& who, const std::string& hand,
                                                const Page& page) = 0;
  virtual StatusOr<Posture> GetPosture(const Principal& who, const std::string& hand,
                                       const std::string& posture) = 0;

  // A posture's label map as a file to send: the one uploaded, or with `propagated` the one
  // registration made for a posture uploaded with an image alone (the reference's bones
  // carried by their poses onto its grid, NIfTI). kNotFound "labels-missing" /
  // "propagated-labels-missing" when there is none.
  virtual StatusOr<std::string> PostureLabelsFile(const Principal& who, const std::string& hand,
                                                  const std::string& posture, bool propagated) = 0;
  // {reference_posture?, repeats?, seed?}: the registration job (or the one already queued
  // or running for the hand).
  virtual StatusOr<Job> StartRegistration(const Principal& who, const std::string& hand,
                                          const nlohmann::json& body) = 0;
  // Pose documents (core/io/pose_json.h), by posture and bone.
  virtual StatusOr<Paged<nlohmann::json>> ListPoses(const Principal& who, const std::string& hand,
                                                    const Page& page) = 0;
  // A person's choice for a flagged pose (core/registration/pose_record.h); the pose
  // document as stored after it. For a posture registered into its image, the propagated map
  // drawn with the old poses is dropped and a registration queued that draws it again.
  virtual StatusOr<nlohmann::json> ReviewPose(const Principal& who, const std::string& hand,
                                              const std::string& posture, const std::string& bone,
                                              const PoseReview& review) = 0;
  // Motion capture (issue 7): a marker file (TRC or CSV) whose segment poses are computed at
  // once; `options` says which frames are the reference and the postures and which markers
  // sit on which segment, `params` is the request as it is stored. Replaces the hand's
  // previous recording.
  virtual StatusOr<nlohmann::json> PutMocap(const Principal& who, const std::string& hand,
                                            const Upload& upload, const SegmentPoseOptions& options,
                                            const nlohmann::json& params) = 0;
  virtual StatusOr<nlohmann::json> GetMocap(const Principal& who, const std::string& hand) = 0;
  // The hand's label table (core/hand/label_table.h: ITK-SNAP, Slicer, FreeSurfer), matched
  // to the bones; without one, back to the default. Every posture upload that names no
  // mapping uses it, and the hand's postures are read again with it (and ingested again;
  // their poses go): a posture that cannot be read with it refuses the table
  // (kFailedPrecondition "label-table-conflict") and nothing changes. Answers {label_mapping,
  // label_table: {format, bones: [{value, name, bone}], others: [{value, name, why}]},
  // reingested_postures}.
  virtual StatusOr<nlohmann::json> SetLabelTable(const Principal& who, const std::string& hand,
                                                 const std::optional<Upload>& table) = 0;
  // The same with a label mapping of the upload form ("MC1:1,PP1:2,...;other=background",
  // core/hand/label_mapping.h) instead of a table; none: the default. Answers {label_mapping,
  // label_table: null, reingested_postures}.
  virtual StatusOr<nlohmann::json> SetLabelMapping(const Principal& who, const std::string& hand,
                                                   const std::optional<std::string>& mapping) = 0;
  // {"source": "mri" (default) | "mocap", ...FitOptionsFromJson's fields}; a MoCap fit uses
  // the preset "mocap" unless told otherwise.
  virtual StatusOr<Job> StartFit(const Principal& who, const std::string& hand,
                                 const nlohmann::json& body) = 0;
  virtual StatusOr<nlohmann::json> GetModel(const Principal& who, const std::string& model) = 0;
  // Forward kinematics of a model: {"coordinates": {"MCP2_flexion": 30, ...}} (degrees;
  // missing ones 0, MC2 fixed) -> {"poses": [the pose of every bone the model has a centroid of]}.
  virtual StatusOr<nlohmann::json> PoseModel(const Principal& who, const std::string& model,
                                             const nlohmann::json& request) = 0;
  // The model's discrepancy report (core/export/report.h) from its hand's poses; with
  // `mocap_model`, the MRI-versus-MoCap comparison in it.
  virtual StatusOr<Report> GetReport(const Principal& who, const std::string& model,
                                     const std::optional<std::string>& mocap_model) = 0;
  // The MRI-versus-MoCap comparison of two of the principal's models (core/mocap/comparison.h).
  virtual StatusOr<Comparison> GetComparison(const Principal& who, const std::string& model,
                                             const std::string& mocap_model) = 0;
  // The model's .osim bundle (a zip) as a file to send: built from the reference posture's
  // segmentation on first request, then kept. kFailedPrecondition when the reference posture's
  // label map is gone.
  virtual StatusOr<std::string> OsimBundleFile(const Principal& who, const std::string& model) = 0;
  // The reference posture's bone surfaces for the model viewer, as a JSON file to send
  // ({bones: [{bone, vertices_mm, triangles}]}, scanner frame, the bundle's decimated surfaces):
  // made on first request, then kept. kFailedPrecondition as for the bundle.
  virtual StatusOr<std::string> ModelMeshesFile(const Principal& who, const std::string& model) = 0;
  // The report's picture of the hand (core/export/hand_figure.h, SVG) from the reference
  // posture's label map, made on first request, then kept. kFailedPrecondition when there is
  // no label map to draw (a MoCap model, a deleted map) or it could not be drawn.
  virtual StatusOr<std::string> ReportFigure(const Principal& who, const std::string& model) = 0;

  virtual StatusOr<Job> GetJob(const Principal& who, const std::string& job) = 0;
  virtual StatusOr<Job> CancelJob(const Principal& who, const std::string& job) = 0;
};

}  // namespace handkin::api
