// A bone pose as the service keeps it: what registration found for one bone in one posture,
// or what a person decided on reviewing it - docs/design.md's pose document as a record
// (codec: core/io/pose_json.h). The registration's working state (the clustered motion before
// refinement, the ICP pairs) is reduced to what the report and a reviewer read.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/registration/registration.h"
#include "core/util/status.h"

namespace handkin {

// How ICP refinement went (registration.h's IcpResult, as kept).
struct RefinementSummary {
  int iterations = 0;
  bool converged = false;
  double rms_mm = 0;
  double initial_rms_mm = 0;
  int pairs = 0;
  double moved_deg = 0;  // from the cluster's mean to the refined pose
};

struct PoseRecord {
  std::string posture;
  Bone bone = Bone::kMC2;
  RigidTransform motion;                               // reference -> posture
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // of the reference points (mm)
  // In the document's units, as stored (eqs. 5, 6): a report shows what registration wrote.
  double sigma_r_deg = 0;
  double sigma_t = 0;  // mm
  int repeats = 0;
  std::vector<PoseCluster> clusters;  // largest first
  int chosen_cluster = -1;
  PoseStatus status = PoseStatus::kOk;
  std::vector<std::string> flags;  // reasons to review
  std::vector<std::string> notes;  // how it was found
  int review_priority = 0;         // 1: look first, 2: then, 0: nothing to review
  std::string path = "clusters";   // registration.h's BonePoseEstimate::path
  bool refined = false;
  std::optional<RefinementSummary> refinement;

  bool HasFlag(std::string_view flag) const;
};

PoseRecord PoseRecordOf(const BonePoseEstimate& estimate);

// A person's review (PUT /v1/hands/{hand}/poses/{posture}/{bone}): choose a cluster (its mean
// becomes the pose, status "reviewed"), or discard the pose (left out of every fit), or take
// a discarded pose back. Exactly one of the two is set.
struct PoseReview {
  std::optional<int64_t> cluster;
  std::optional<bool> discard;
};

// The pose after the review: flagged "reviewed" or "discarded-by-review" once, review
// priority 0; a chosen cluster's mean and sigmas become the pose's. kInvalidArgument
// "review-invalid" for a cluster that does not exist, or for taking back a pose registration found
// no motion for (no-points, no-estimate, cluster-too-small: only a cluster can give it one).
StatusOr<PoseRecord> ReviewPose(const PoseRecord& pose, const PoseReview& review);

}  // namespace handkin
