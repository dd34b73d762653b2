// Registration (eqs. 1-6): every posture's bones against the reference posture's; one pose
// row per (posture, bone), replaced when the job runs again. What to register and how the
// results are stored is decided here; the postures are registered by the server's executor
// (server/service/executor/: this process's threads, or Slurm array tasks).
#include <fmt/format.h>

#include "api/requests.h"
#include "core/io/json_parse.h"
#include "core/util/clock.h"
#include "server/service/executor/registration_executor.h"
#include "server/service/jobs/job_kind.h"
#include "server/service/jobs/posture_points.h"
#include "server/store/pose_store.h"

namespace handkin {
namespace {

// Stores one posture's poses in one transaction, unless the posture (or the reference) was
// uploaded again while it was registered: then these poses describe files that are gone, the
// upload dropped the old ones, and the next registration computes them from what is stored.
StatusOr<bool> StorePoses(JobContext& c, const PostureFiles& reference, const PostureFiles& posture,
                          const std::vector<PoseRow>& poses, const std::function<Status()>& also) {
  WriteTransaction tx(c.db);
  HANDKIN_RETURN_IF_ERROR(tx.status());
  HANDKIN_ASSIGN_OR_RETURN(const bool posture_current, posture.StillStored(c.db, *c.job.hand_id));
  HANDKIN_ASSIGN_OR_RETURN(const bool reference_current,
                           reference.StillStored(c.db, *c.job.hand_id));
  if (!posture_current || !reference_current) return false;
  PoseStore store(c.db);
  for (const PoseRow& row : poses)
    HANDKIN_RETURN_IF_ERROR(store.Put(*c.job.hand_id, row, c.job.id, WallClock()));
  if (also) HANDKIN_RETURN_IF_ERROR(also());
  HANDKIN_RETURN_IF_ERROR(tx.Commit());
  return true;
}

}  // namespace

// Every posture without poses yet, against the reference posture (a posture whose poses an
// interrupted run wrote is done; its rows would be replaced by a run that redid it). Result:
// {"postures": n stored, "poses": m, "stale": postures uploaded again meanwhile, not stored}.
StatusOr<nlohmann::json> RunRegistrationJob(JobContext& c) {
  HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json params, ParseJson(c.job.params));
  // Checked again here: a job queued by an older server (or written by hand) is data too.
  HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json checked, api::RegistrationParams(params));
  if (!params.contains("reference_posture") || !params["reference_posture"].is_string())
    return InvalidArgumentError("job-params-invalid", "a registration names its reference");
  const std::string reference_name = params["reference_posture"].get<std::string>();
  RegistrationPlan plan;
  plan.options.repeats = static_cast<int>(checked.value("repeats", int64_t{plan.options.repeats}));
  plan.options.seed =
      static_cast<uint64_t>(checked.value("seed", static_cast<int64_t>(plan.options.seed)));
  HANDKIN_ASSIGN_OR_RETURN(const std::vector<PostureFiles> postures,
                           PosturesOf(c.backend, c.db, *c.job.hand_id));
  for (const PostureFiles& p : postures) {
    plan.stored.push_back(&p);
    if (p.name == reference_name) {
      plan.reference = &p;
      continue;
    }
    HANDKIN_ASSIGN_OR_RETURN(const int64_t done,
                             PoseStore(c.db).CountInPosture(*c.job.hand_id, p.name));
    if (done == 0) plan.todo.push_back(&p);
  }
  if (!plan.reference) {
    return FailedPreconditionError("reference-posture-missing",
                                   fmt::format("no label map for {}", reference_name));
  }
  const PostureFiles& reference = *plan.reference;
  const StorePosturePoses store = [&](const PostureFiles& posture,
                                      const std::vector<PoseRow>& poses,
                                      const std::function<Status()>& also) {
    return StorePoses(c, reference, posture, poses, also);
  };
  HANDKIN_ASSIGN_OR_RETURN(const RegistrationCounts counts, c.executor.Register(c, plan, store));
  return nlohmann::json{
      {"postures", counts.postures}, {"poses", counts.poses}, {"stale", counts.stale}};
}

}  // namespace handkin
