// Fitting (eqs. 7-15): the hand's poses (from registration, or from its motion capture)
// fitted with the job's options; the model stored under the job's id.
#include "core/fitting/chain_fit.h"
#include "core/fitting/hand_fit.h"
#include "core/io/json_parse.h"
#include "core/io/model_json.h"
#include "core/io/pose_set_json.h"
#include "core/util/clock.h"
#include "server/service/jobs/job_kind.h"
#include "server/store/mocap_store.h"
#include "server/store/model_store.h"
#include "server/store/pose_store.h"

namespace handkin {

// The hand's poses fitted with the job's options; the model stored under the job's id.
StatusOr<nlohmann::json> RunFitJob(JobContext& c) {
  Database& db = c.db;
  const Job& job = c.job;
  HANDKIN_ASSIGN_OR_RETURN(nlohmann::json params, ParseJson(job.params));
  const std::string source = params.value("source", "mri");
  params.erase("source");
  HANDKIN_ASSIGN_OR_RETURN(const HandFitOptions options, FitOptionsFromJson(params));
  nlohmann::json doc = {{"poses", nlohmann::json::array()}};
  if (source == "mocap") {
    // The recording's segment poses, as computed when it was uploaded.
    const StatusOr<MocapRow> mocap = MocapStore(db).Get(*job.hand_id);
    if (!mocap.ok()) {
      if (mocap.status().code() != StatusCode::kNotFound) return mocap.status();
      return FailedPreconditionError("poses-missing", "the motion capture is gone");
    }
    HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json recording, ParseJson(mocap->result));
    doc["poses"] = recording.value("poses", nlohmann::json::array());
  } else {
    HANDKIN_ASSIGN_OR_RETURN(const std::vector<PoseRow> rows, PoseStore(db).List(*job.hand_id));
    for (const PoseRow& row : rows) {
      HANDKIN_ASSIGN_OR_RETURN(nlohmann::json pose, ParseJson(row.document));
      doc["poses"].push_back(std::move(pose));
    }
  }
  PoseSet poses;
  HANDKIN_RETURN_IF_ERROR(AddPoseSetJson(doc, &poses));
  HANDKIN_ASSIGN_OR_RETURN(const HandFit fit, FitHand(poses, options, c.pool, c.progress));
  const std::vector<FingerChainFit> chains = FitFingerChains(fit, poses, {}, c.pool);
  const std::string model_id = job.id;  // one model per job, however often it runs
  std::optional<std::string> reference;
  if (source == "mri") {
    HANDKIN_ASSIGN_OR_RETURN(reference, LatestReferencePosture(db, *job.hand_id));
  }
  const nlohmann::json model = ModelJson(ModelOf(fit, poses,
                                                 {.id = model_id,
                                                  .hand = *job.hand_id,
                                                  .chains = &chains,
                                                  .reference_posture = reference,
                                                  .source = source}));
  HANDKIN_RETURN_IF_ERROR(ModelStore(db).Put({.id = model_id,
                                              .hand_id = *job.hand_id,
                                              .job_id = job.id,
                                              .request = job.params,
                                              .document = DumpJson(model),
                                              .created_at = WallClock()}));
  return nlohmann::json{{"model", model_id}, {"dof", fit.dof}};
}

}  // namespace handkin
