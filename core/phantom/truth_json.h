// The phantom's truth.json: every bone's pose per posture, every joint's axes and angles, the
// grids and what was done to each scan ({"format": "handkin-phantom-truth", "version": 1,
// ...}). Written by `handkin phantom` beside its scans and read by every command and benchmark
// that measures against the truth.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>

#include "core/phantom/phantom.h"

namespace handkin {

nlohmann::json PhantomTruthJson(const PhantomTruth& truth);
// kInvalidArgument "truth-invalid" for a document of another shape.
StatusOr<PhantomTruth> PhantomTruthFromJson(const nlohmann::json& document);

// Written aside and renamed, so a reader never sees half a file.
Status WritePhantomTruth(const PhantomTruth& truth, const std::string& path);
StatusOr<PhantomTruth> ReadPhantomTruth(const std::string& path);

}  // namespace handkin
