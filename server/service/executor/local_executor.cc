// The `local` executor: each posture read and registered on the worker's thread pool, in turn.
#include <memory>

#include "core/io/json_parse.h"
#include "core/io/pose_json.h"
#include "server/service/executor/registration_executor.h"
#include "server/service/jobs/job_kind.h"

namespace handkin {
namespace {

class LocalExecutor : public RegistrationExecutor {
 public:
  std::string_view name() const override { return "local"; }

  StatusOr<RegistrationCounts> Register(JobContext& c, const RegistrationPlan& plan,
                                        const StorePosturePoses& store) override {
    const VolumeLimits limits = c.backend.UploadLimits();
    const int64_t total = static_cast<int64_t>(plan.todo.size()) + 1;
    c.progress.Report(0, total, "reading the reference posture");
    HANDKIN_ASSIGN_OR_RETURN(std::vector<BonePoints> ref_points,
                             PointsOf(*plan.reference, limits, c.pool));
    std::vector<ReferenceBone> ref;
    for (BonePoints& b : ref_points)
      ref.push_back(PrepareReferenceBone(std::move(b), plan.options));

    RegistrationCounts counts;
    for (size_t i = 0; i < plan.todo.size(); ++i) {
      const PostureFiles& posture = *plan.todo[i];
      if (c.progress.IsCancelled()) return CancelledError("registration stopped");
      c.progress.Report(static_cast<int64_t>(i) + 1, total, posture.name);
      HANDKIN_ASSIGN_OR_RETURN(const std::vector<BonePoints> points,
                               PointsOf(posture, limits, c.pool));
      const std::vector<BonePoseEstimate> estimates =
          RegisterPosture(ref, points, posture.name, plan.options, c.pool);
      if (c.progress.IsCancelled()) return CancelledError("registration stopped");
      std::vector<PoseRow> poses;
      for (const BonePoseEstimate& e : estimates)
        poses.push_back({posture.name, std::string(NameOf(e.bone)), DumpJson(PoseEstimateJson(e))});
      HANDKIN_ASSIGN_OR_RETURN(const bool stored, store(posture, poses, nullptr));
      if (stored) {
        ++counts.postures;
        counts.poses += static_cast<int64_t>(poses.size());
      } else {
        ++counts.stale;
      }
    }
    return counts;
  }
};

}  // namespace

std::unique_ptr<RegistrationExecutor> MakeLocalExecutor() {
  return std::make_unique<LocalExecutor>();
}

}  // namespace handkin
