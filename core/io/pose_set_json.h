// The codec of a PoseSet: docs/design.md's pose document {"poses": [...]}, each pose with its
// rotation, centroid displacement, centroid, sigmas and status (docs/schemas/pose.schema.json).
// What registration writes carries more (clusters, flags: core/io/pose_json.h); this reads
// any such document and keeps what fitting needs.
#pragma once

#include <nlohmann/json_fwd.hpp>

#include "core/fitting/pose_set.h"
#include "core/util/status.h"

namespace handkin {

// Adds the document's poses to `set` (several documents may be merged by calling this
// repeatedly; a later pose of the same posture and bone replaces an earlier one). Poses with
// status "discarded" are kept as discarded. kInvalidArgument "poses-invalid" for a document
// that is not one; `set` may then hold the poses before the bad one.
Status AddPoseSetJson(const nlohmann::json& document, PoseSet* set);

// The same document back, postures in the order they were added, bones in topology order.
nlohmann::json PoseSetJson(const PoseSet& set);

}  // namespace handkin
