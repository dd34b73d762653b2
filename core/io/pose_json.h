// docs/design.md's bone pose document (docs/schemas/pose.schema.json) for registration results:
//   {"posture", "bone", "rotation", "quaternion", "translation_mm", "centroid_mm",
//    "sigma_r_deg", "sigma_t_mm", "repeats", "clusters": [{"size", "quaternion",
//    "translation_mm", ...}], "chosen_cluster", "status", "flags", ...}
// `GET /v1/hands/{hand}/poses` returns {"poses": [...]}; `handkin register --json` prints the
// same. The record is core/registration/pose_record.h.
#pragma once

#include <nlohmann/json.hpp>

#include "core/registration/pose_record.h"

namespace handkin {

nlohmann::json PoseRecordJson(const PoseRecord& pose);
inline nlohmann::json PoseEstimateJson(const BonePoseEstimate& estimate) {
  return PoseRecordJson(PoseRecordOf(estimate));
}

// PoseRecordFromJson(PoseRecordJson(p)) is `p` (to rounding). The pose's geometry, posture and
// bone are required; the rest may be absent (a pose document written by hand, or the
// phantom's truth). kInvalidArgument "poses-invalid" naming the first member of another shape.
StatusOr<PoseRecord> PoseRecordFromJson(const nlohmann::json& document);

// {"cluster": k} or {"discard": true|false}; kInvalidArgument "review-invalid" otherwise.
StatusOr<PoseReview> PoseReviewFromJson(const nlohmann::json& review);

// A stored pose document after a review: decoded and reviewed as a record (ReviewPose's
// rules), then only what the review changes written into the stored document - status,
// flags, review priority and, for a chosen cluster, the geometry, its sigmas (as the cluster
// has them), chosen_cluster and refined - so every other member stays as registration wrote it.
StatusOr<nlohmann::json> ReviewPoseDocument(const nlohmann::json& stored, const PoseReview& review);

}  // namespace handkin
