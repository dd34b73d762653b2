// The phantom's true bone poses as a PoseSet: what joint fitting is tested and benchmarked
// on when registration is to be left out (exactly, or with a registration's errors added).
#pragma once

#include <cstdint>

#include "core/fitting/pose_set.h"
#include "core/phantom/phantom.h"

namespace handkin {

// The true poses (every posture but the reference), with the given confidences recorded.
PoseSet TruthPoses(const PhantomTruth& truth, double sigma_r = 0, double sigma_t = 0);

// The true poses as a registration would measure them: every pose turned about its centroid
// by an isotropic random rotation with RMS angle sigma_r (radians) and its centroid moved by
// an isotropic random displacement with RMS length sigma_t (mm); those sigmas are recorded as
// the poses' confidences. Deterministic for a seed.
PoseSet NoisyTruthPoses(const PhantomTruth& truth, double sigma_r, double sigma_t, uint64_t seed);

}  // namespace handkin
