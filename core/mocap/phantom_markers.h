// Synthetic motion capture for the phantom: three skin markers per segment (the palm one
// segment, on MC4), recorded in the reference posture (frame 1) and every other posture
// (frames 2, 3, ...), so the MRI-versus-MoCap comparison runs on built-in data.
//
// Skin-motion artefact: each marker slides over its bone, mostly along the bone's long axis,
// by up to `skin_artefact_mm` times how far the segment's proximal joint is flexed (its
// coordinates' magnitude over 90 degrees, capped at 1), in a direction drawn per marker; then
// camera noise. With both at 0 the markers move rigidly with their bones.
#pragma once

#include <cstdint>

#include "core/mocap/marker_trajectories.h"
#include "core/phantom/phantom.h"
#include "core/util/status.h"

namespace handkin {

struct PhantomMarkerOptions {
  double skin_artefact_mm = 2.0;
  double noise_mm = 0.1;        // per coordinate, RMS
  double rate_hz = 100;         // frames are 1 / rate apart
  double skin_height_mm = 6.0;  // markers sit this far dorsal of the bone's centroid axis
  uint64_t seed = 1;

  bool IsValid(std::string* why) const;
};

// Marker names follow MarkerSet::Default(): "PP2_1".."PP2_3", "PALM_1".."PALM_3".
StatusOr<MarkerTrajectories> SimulatePhantomMarkers(const PhantomTruth& truth,
                                                    const PhantomMarkerOptions& options);

}  // namespace handkin
