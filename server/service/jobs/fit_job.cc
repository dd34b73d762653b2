// Fitting (eqs. 7-15): the hand's poses (from registration, or from its motion capture)
// fitted with the job's options; the model stored under the job's id.
#include "core/fitting/chain_fit.h"
#include "core/fitting/hand_fit.h"
#include "core/io/json_parse.h"
#include "core/io/model_json.h"
#include "core/io/pose_set_json.h"
#include "server/service/jobs/job_kind.h"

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
    Statement s = db.Prepare("SELECT result FROM mocap WHERE hand_id = ?");
    s.Bind(1, *job.hand_id);
    HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) return FailedPreconditionError("poses-missing", "the motion capture is gone");
    HANDKIN_ASSIGN_OR_RETURN(const nlohmann::json recording, ParseJson(s.Text(0)));
    doc["poses"] = recording.value("poses", nlohmann::json::array());
  } else {
    Statement s = db.Prepare("SELECT pose FROM poses WHERE hand_id = ? ORDER BY posture, bone");
    s.Bind(1, *job.hand_id);
    while (true) {
      HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
      if (!row) break;
      HANDKIN_ASSIGN_OR_RETURN(nlohmann::json pose, ParseJson(s.Text(0)));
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
  nlohmann::json model = ModelJson(fit, poses,
                                   {.id = model_id,
                                    .hand = *job.hand_id,
                                    .chains = &chains,
                                    .reference_posture = reference.value_or("")});
  model["source"] = source;
  Statement put = db.Prepare(
      "INSERT INTO models (id, hand_id, job_id, request, model, created_at) "
      "VALUES (?, ?, ?, ?, ?, ?) ON CONFLICT (id) DO UPDATE SET model = excluded.model");
  put.Bind(1, model_id).Bind(2, *job.hand_id).Bind(3, job.id).Bind(4, job.params);
  put.Bind(5, DumpJson(model)).Bind(6, WallClock());
  HANDKIN_RETURN_IF_ERROR(put.Run());
  return nlohmann::json{{"model", model_id}, {"dof", fit.dof}};
}

}  // namespace handkin
