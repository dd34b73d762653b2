// Ingest: runs after a label map is stored, so that registration finds the posture's points
// ready.
#include <fmt/format.h>

#include <algorithm>

#include "core/io/json_parse.h"
#include "core/util/clock.h"
#include "server/service/jobs/job_kind.h"
#include "server/service/jobs/posture_points.h"
#include "server/store/database.h"
#include "server/store/posture_store.h"

namespace handkin {

// A posture's ingest: its bone points extracted and stored, their counts shown on the
// posture. Result: {"posture", "points": {bone: count}, "stale": false}, or {"posture",
// "stale": true} when the posture's files or mapping changed while it ran (nothing written).
StatusOr<nlohmann::json> RunIngestJob(JobContext& c) {
  SqliteBackend& backend = c.backend;
  Database& db = c.db;
  const Job& job = c.job;
  HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json params, ParseJson(job.params));
  if (!params.contains("posture") || !params["posture"].is_string())
    return InvalidArgumentError("job-params-invalid", "an ingest names its posture");
  const std::string name = params["posture"].get<std::string>();
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<PostureFiles> postures,
                           PosturesOf(backend, db, *job.hand_id));
  const auto it = std::find_if(postures.begin(), postures.end(),
                               [&](const PostureFiles& p) { return p.name == name; });
  if (it == postures.end()) {
    return FailedPreconditionError("posture-not-found",
                                   fmt::format("{} has no label map (any more)", name));
  }
  c.progress.Report(0, 1, "extracting points of " + name);
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<BonePoints> points,
                           PointsOf(*it, backend.UploadLimits(), c.pool));
  nlohmann::json counts = nlohmann::json::object();
  for (const BonePoints& b : points) counts[std::string(NameOf(b.bone))] = b.points.size();
  WriteTransaction tx(db);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  // A new label map, image or label table since the files were resolved: these counts
  // describe what is gone, and the change queued another ingest that counts what is there.
  HANDKIN_ASSIGN_OR_RETURN(const bool current, it->StillStored(db, *job.hand_id));
  if (!current) return nlohmann::json{{"posture", name}, {"stale", true}};
  HANDKIN_RETURN_IF_ERROR(
      PostureStore(db).SetIngestedPoints(*job.hand_id, name, DumpJson(counts), WallClock()));
  HANDKIN_RETURN_IF_ERROR(tx.Commit());
  return nlohmann::json{{"posture", name}, {"points", counts}, {"stale", false}};
}

}  // namespace handkin
