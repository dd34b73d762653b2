// A recording's segment poses as the service stores them with the recording and `handkin
// mocap` prints them: {"reference_frame", "postures": [names], "segments": [{segment, bones,
// origin_mm, axes: {x, y, z}}], "skipped": [...], "poses": docs/design.md's pose documents}.
#pragma once

#include <nlohmann/json_fwd.hpp>

#include "core/mocap/segment_poses.h"

namespace handkin {

nlohmann::json SegmentPosesJson(const SegmentPoses& poses);

}  // namespace handkin
