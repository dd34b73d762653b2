// Registration (eqs. 1-6): every posture's bones against the reference posture's; one pose
// row per (posture, bone), replaced when the job runs again.
#include <fmt/format.h>

#include "api/requests.h"
#include "core/io/json_parse.h"
#include "core/io/pose_json.h"
#include "core/registration/registration.h"
#include "core/util/clock.h"
#include "server/service/jobs/job_kind.h"
#include "server/service/jobs/posture_points.h"
#include "server/store/pose_store.h"

namespace handkin {

// Every posture without poses yet, against the reference posture (a posture whose poses an
// interrupted run wrote is done; its rows would be replaced by a run that redid it). Result:
// {"postures": n stored, "poses": m, "stale": postures uploaded again meanwhile, not stored}.
StatusOr<nlohmann::json> RunRegistrationJob(JobContext& c) {
  SqliteBackend& backend = c.backend;
  Database& db = c.db;
  const Job& job = c.job;
  JobProgress& progress = c.progress;
  ParallelFor& pool = c.pool;
  HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json params, ParseJson(job.params));
  // Checked again here: a job queued by an older server (or written by hand) is data too.
  HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json checked, api::RegistrationParams(params));
  if (!params.contains("reference_posture") || !params["reference_posture"].is_string())
    return InvalidArgumentError("job-params-invalid", "a registration names its reference");
  const std::string reference_name = params["reference_posture"].get<std::string>();
  RegistrationOptions options;
  options.repeats = static_cast<int>(checked.value("repeats", int64_t{options.repeats}));
  options.seed = static_cast<uint64_t>(checked.value("seed", static_cast<int64_t>(options.seed)));
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<PostureFiles> postures,
                           PosturesOf(backend, db, *job.hand_id));
  const PostureFiles* reference = nullptr;
  std::vector<const PostureFiles*> todo;
  for (const PostureFiles& p : postures) {
    if (p.name == reference_name) {
      reference = &p;
      continue;
    }
    HANDKIN_ASSIGN_OR_RETURN(const int64_t done,
                             PoseStore(db).CountInPosture(*job.hand_id, p.name));
    if (done == 0) todo.push_back(&p);
  }
  if (!reference) {
    return FailedPreconditionError("reference-posture-missing",
                                   fmt::format("no label map for {}", reference_name));
  }
  const int64_t total = static_cast<int64_t>(todo.size()) + 1;
  progress.Report(0, total, "reading the reference posture");
  HANDKIN_ASSIGN_OR_RETURN(std::vector<BonePoints> ref_points,
                           PointsOf(*reference, backend.UploadLimits(), pool));
  std::vector<ReferenceBone> ref;
  for (BonePoints& b : ref_points) ref.push_back(PrepareReferenceBone(std::move(b), options));

  int64_t poses = 0, stale = 0;
  for (size_t i = 0; i < todo.size(); ++i) {
    if (progress.IsCancelled()) return CancelledError("registration stopped");
    progress.Report(static_cast<int64_t>(i) + 1, total, todo[i]->name);
    HANDKIN_ASSIGN_OR_RETURN(const std::vector<BonePoints> points,
                             PointsOf(*todo[i], backend.UploadLimits(), pool));
    const std::vector<BonePoseEstimate> estimates =
        RegisterPosture(ref, points, todo[i]->name, options, pool);
    if (progress.IsCancelled()) return CancelledError("registration stopped");
    WriteTransaction tx(db);
    HANDKIN_RETURN_IF_ERROR(tx.status());
    // A posture (or the reference) uploaded again while it was registered: these poses
    // describe files that are gone, and the upload dropped the old ones. The next
    // registration computes them from what is stored now.
    HANDKIN_ASSIGN_OR_RETURN(const bool posture_current, todo[i]->StillStored(db, *job.hand_id));
    HANDKIN_ASSIGN_OR_RETURN(const bool reference_current,
                             reference->StillStored(db, *job.hand_id));
    if (!posture_current || !reference_current) {
      ++stale;
      continue;
    }
    PoseStore store(db);
    for (const BonePoseEstimate& e : estimates) {
      const PoseRow row{todo[i]->name, std::string(NameOf(e.bone)), DumpJson(PoseEstimateJson(e))};
      HANDKIN_RETURN_IF_ERROR(store.Put(*job.hand_id, row, job.id, WallClock()));
      ++poses;
    }
    HANDKIN_RETURN_IF_ERROR(tx.Commit());
  }
  return nlohmann::json{
      {"postures", static_cast<int64_t>(todo.size()) - stale}, {"poses", poses}, {"stale", stale}};
}

}  // namespace handkin
