// The phantom's postures: joint coordinates that cover every joint's range of motion,
// extremes included, with the correlations of real hands (fingers flex together, spread
// together), free of collisions between bones, plus the small motion of the whole hand
// between scans.
//
// Each coordinate's values over the postures are stratified (a Latin hypercube after a rank
// transform of correlated latent values), and the lowest and highest take the range's ends
// exactly; a posture whose bones come closer than the clearance is relaxed toward the
// reference posture until they do not.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/phantom/hand_model.h"

namespace handkin {

struct PostureSamplerOptions {
  int count = 50;                      // postures besides the reference posture
  double global_rotation_deg = 3.0;    // the whole hand moves up to this between scans
  double global_translation_mm = 3.0;  // ... and this
  double clearance_mm = 0.6;           // least distance between bones not sharing a joint
  bool IsValid(std::string* why) const;
};

struct Posture {
  std::string name;     // "p00" for the reference posture, then "p01", ...
  RigidTransform root;  // the motion of MC2 (and with it the whole hand)
  JointCoordinates coordinates;
  std::array<RigidTransform, kBoneCount> poses;  // every bone, from the reference posture
  int relaxations = 0;  // how often the posture was relaxed to clear a collision
};

// Posture 0 is the reference posture (identity poses). Deterministic for a seed.
std::vector<Posture> SamplePostures(const HandModel& model, const PostureSamplerOptions& options,
                                    uint64_t seed);

// The least clearance (mm) between any two bones that do not share a joint, estimated from
// surface samples; used by SamplePostures and by tests.
double MinimumClearance(const HandModel& model,
                        const std::array<RigidTransform, kBoneCount>& poses);

}  // namespace handkin
