// DESIGN.md's model JSON: what `GET /v1/models/{model}` returns and `handkin fit --json`
// prints. Angles in degrees, positions in mm, axes in the scanner frame of the reference
// posture (eqs. 9-15) and, under "in_parent", in the parent bone's frame: origin at the
// parent's centroid, x radial, y distal, z = x cross y (palmar for a right hand, dorsal for
// a left one), from the hand frame the fit estimated ("frame").
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string_view>
#include <vector>

#include "core/fitting/chain_fit.h"
#include "core/fitting/hand_fit.h"

namespace handkin {

struct ModelJsonOptions {
  std::string_view id;    // empty: null
  std::string_view hand;  // empty: null
  const std::vector<FingerChainFit>* chains = nullptr;
};

nlohmann::json ModelJson(const HandFit& fit, const PoseSet& poses, const ModelJsonOptions& options);

}  // namespace handkin
