// DESIGN.md's bone pose JSON for registration results:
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

}  // namespace handkin
