// What a hand's poses say together that no single posture does (issue 13).
//
// A bone flagged in most postures is rarely wrong by chance in each: the reference posture's
// own view of it is off (its segmentation, a banding stripe along it in the reference image),
// or the bone is too small for the grid. Every pose of that bone then carries the same error,
// and so does the joint fitted from them, whose bootstrap cone cannot show it (an error that
// every posture shares has no spread). On the seed-11 phantom at 0.76 mm the reference's PD5
// put 16 of 20 postures' PD5 5-11 deg off, all 20 flagged, and DIP5's fitted axis 10 deg off
// with a 95 % cone of 2.2 deg (registration_bench, image_registration_bench, 2026-12-22).
// A lab member reviewing 50 scans learns it once, from the registration job's result, instead
// of pose by pose.
#pragma once

#include <vector>

#include "core/registration/pose_record.h"

namespace handkin {

struct BoneFlagCount {
  Bone bone = Bone::kMC2;
  int needs_review = 0;  // flagged, or discarded by registration (not by a person)
  int postures = 0;      // postures with a pose of the bone
};

struct ReviewSummaryOptions {
  double min_share = 0.5;  // more than this share of the bone's postures ...
  int min_postures = 5;    // ... of at least this many (fewer say little)
};

// The bones whose poses need review in more than min_share of their postures, in bone order.
// A pose a person reviewed (status "reviewed", or discarded by review) no longer counts.
std::vector<BoneFlagCount> BonesFlaggedInMostPostures(const std::vector<PoseRecord>& poses,
                                                      const ReviewSummaryOptions& options = {});

}  // namespace handkin
