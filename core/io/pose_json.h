// docs/design.md's bone pose JSON for registration results:
//   {"posture", "bone", "rotation", "quaternion", "translation_mm", "centroid_mm",
//    "sigma_r_deg", "sigma_t_mm", "repeats", "clusters": [{"size", "quaternion",
//    "translation_mm", ...}], "chosen_cluster", "status", "flags", ...}
// `GET /v1/hands/{hand}/poses` returns {"poses": [...]}; `handkin register --json` prints the
// same.
#pragma once

#include <nlohmann/json.hpp>

#include "core/registration/registration.h"

namespace handkin {

nlohmann::json PoseEstimateJson(const BonePoseEstimate& estimate);

// A person's review of a pose (PUT /v1/hands/{hand}/poses/{posture}/{bone}): `{"cluster": k}`
// makes cluster k's mean the pose (status "reviewed"), `{"discard": true}` discards it (left
// out of every fit), `{"discard": false}` takes a discarded pose back. Returns the new pose
// JSON; kInvalidArgument "review-invalid" for anything else or a cluster that does not exist.
StatusOr<nlohmann::json> ReviewPose(const nlohmann::json& pose, const nlohmann::json& review);

}  // namespace handkin
