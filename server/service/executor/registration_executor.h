// Where a registration's postures are registered: in this process (`local`, the workers'
// threads - the default) or as one Slurm array job (`slurm`, slurm_executor.h), chosen by
// `handkin serve --executor`. The registration job (server/service/jobs/registration_job.cc)
// decides what to register and stores what comes back; an executor only computes. Both give
// the same poses for the same seed: a client cannot tell them apart except by speed.
#pragma once

#include <functional>
#include <memory>
#include <string_view>
#include <vector>

#include "api/records.h"
#include "core/registration/registration.h"
#include "core/util/status.h"
#include "server/service/jobs/posture_points.h"

namespace handkin {

struct JobContext;

// What to register: every posture of `todo` against `reference`, with these options.
struct RegistrationPlan {
  const PostureFiles* reference = nullptr;
  std::vector<const PostureFiles*> todo;    // postures without poses, in upload order
  std::vector<const PostureFiles*> stored;  // every posture with a label map (re-attaching)
  RegistrationOptions options;
};

// Takes one posture's poses - pose documents (core/io/pose_json.h), one per bone, as
// registration wrote them - into the store in one transaction, with `also` (the executor's
// own record of it, may be null) in the same transaction. Returns false, storing nothing,
// when the posture or the reference was uploaded again since `posture` was resolved (stale).
using StorePosturePoses =
    std::function<StatusOr<bool>(const PostureFiles& posture, const std::vector<PoseRow>& poses,
                                 const std::function<Status()>& also)>;

// What a registration did: postures stored, poses stored, postures found stale.
struct RegistrationCounts {
  int64_t postures = 0, poses = 0, stale = 0;
};

class RegistrationExecutor {
 public:
  virtual ~RegistrationExecutor() = default;
  virtual std::string_view name() const = 0;
  // Registers the plan's postures, calling `store` once per finished posture on this thread,
  // and reports progress through the context. Cancelled (CancelledError) when the job is.
  virtual StatusOr<RegistrationCounts> Register(JobContext& context, const RegistrationPlan& plan,
                                                const StorePosturePoses& store) = 0;
  // Work handed out for jobs that have ended another way (cancelled while queued, failed,
  // out of attempts) is stopped and its files removed. Called by an idle worker.
  virtual Status CollectAbandoned(Database& /*db*/) { return Status::Ok(); }
};

// Today's registration: posture after posture on the worker's threads.
std::unique_ptr<RegistrationExecutor> MakeLocalExecutor();

}  // namespace handkin
