#include "core/registration/pose_record.h"

#include <fmt/format.h>

#include <algorithm>

#include "core/geometry/rotation.h"

namespace handkin {

// Here beside the record that carries it (not in registration.cc), so that what reads pose
// documents need not link the registration.
std::string_view NameOf(PoseStatus status) {
  switch (status) {
    case PoseStatus::kOk: return "ok";
    case PoseStatus::kFlagged: return "flagged";
    case PoseStatus::kDiscarded: return "discarded";
    case PoseStatus::kReviewed: return "reviewed";
  }
  return "unknown";
}

std::optional<PoseStatus> PoseStatusFromName(std::string_view name) {
  for (PoseStatus s :
       {PoseStatus::kOk, PoseStatus::kFlagged, PoseStatus::kDiscarded, PoseStatus::kReviewed})
    if (NameOf(s) == name) return s;
  return std::nullopt;
}

bool PoseRecord::HasFlag(std::string_view flag) const {
  return std::find(flags.begin(), flags.end(), flag) != flags.end();
}

PoseRecord PoseRecordOf(const BonePoseEstimate& e) {
  PoseRecord r;
  r.posture = e.posture;
  r.bone = e.bone;
  r.motion = e.motion;
  r.centroid = e.centroid;
  r.sigma_r_deg = RadToDeg(e.sigma_r);
  r.sigma_t = e.sigma_t;
  r.repeats = e.repeats;
  r.clusters = e.clusters;
  r.chosen_cluster = e.chosen_cluster;
  r.status = e.status;
  r.flags = e.flags;
  r.notes = e.notes;
  r.review_priority = e.review_priority;
  r.path = e.path;
  r.refined = e.refined;
  if (e.refinement) {
    r.refinement = RefinementSummary{
        e.refinement->iterations,
        e.refinement->converged,
        e.refinement->rms_mm,
        e.refinement->initial_rms_mm,
        e.refinement->pairs,
        RadToDeg(AngDist(e.refinement->motion.rotation, e.clustered_motion.rotation))};
  }
  return r;
}

StatusOr<PoseRecord> ReviewPose(const PoseRecord& pose, const PoseReview& review) {
  const auto invalid = [](std::string why) {
    return InvalidArgumentError("review-invalid", std::move(why));
  };
  if (review.cluster.has_value() == review.discard.has_value())
    return invalid(R"(a review is {"cluster": k} or {"discard": true|false})");
  PoseRecord out = pose;
  // A person has decided: the pose is no longer waiting for review, and says so once.
  const auto decided = [&out](const char* flag) {
    if (!out.HasFlag(flag)) out.flags.emplace_back(flag);
    out.review_priority = 0;
  };
  if (review.discard) {
    // Registration found no motion for these: there is nothing to take back, only a cluster
    // to choose.
    if (!*review.discard && (pose.HasFlag("no-points") || pose.HasFlag("no-estimate") ||
                             pose.HasFlag("cluster-too-small"))) {
      return invalid(R"(registration found no pose to keep here: choose a cluster {"cluster": k})");
    }
    out.status = *review.discard ? PoseStatus::kDiscarded : PoseStatus::kReviewed;
    decided(*review.discard ? "discarded-by-review" : "reviewed");
    return out;
  }
  const int64_t k = *review.cluster;
  if (k < 0 || k >= static_cast<int64_t>(pose.clusters.size()))
    return invalid(fmt::format("cluster {} does not exist for this pose", k));
  const PoseCluster& c = pose.clusters[static_cast<size_t>(k)];
  out.motion = RigidTransform::FromCentroidDisplacement(c.rotation, c.displacement, pose.centroid);
  out.sigma_r_deg = RadToDeg(c.sigma_r);
  out.sigma_t = c.sigma_t;
  out.chosen_cluster = static_cast<int>(k);
  out.status = PoseStatus::kReviewed;
  out.refined = false;  // the cluster's mean, as a person chose it
  decided("reviewed");
  return out;
}

}  // namespace handkin
