// How well a fitted joint's axes are known: a bootstrap over postures.
//
// The postures are resampled with replacement, the joint's selected type is fitted again to
// each resample (as joint_fit.h fits it, without cross-validation), and each axis of each refit
// is compared with the full fit's: the angle between the directions (the sign is not data: a
// flipped axis is the same axis), and the distance of the refit's axis line from the full
// fit's axis point nearest the joint (JointReferencePoint). The 95th percentiles of the two
// over the resamples are the axis's 95 % direction cone and position radius. A refit's free
// axes are matched to the full fit's by direction first (a fresh fit may return them in
// another order). Where a
// resample's fit does not converge it still counts: leaving it out would make the region
// smaller exactly where the data is weakest.
//
// Deterministic: resample r of joint j draws from MixSeed(seed, j, r) whatever the threads.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/fitting/joint_fit.h"
#include "core/fitting/joint_observations.h"

namespace handkin {

struct BootstrapOptions {
  int resamples = 200;  // 0: no uncertainty computed
  uint64_t seed = 1;
  // A joint seen in fewer postures gets none: with n postures a resample repeats one posture
  // n times with probability n^(1-n) (11 % at 3), and a fit to one posture is no fit, so the
  // "95 % cone" would be set by degenerate draws.
  int min_postures = 8;
  bool IsValid(std::string* why) const;
};

// The postures of resample `r`: row indices of `obs`, drawn with replacement.
std::vector<size_t> ResampleRows(size_t rows, const BootstrapOptions& options, Joint joint, int r);

// Per axis of `fit`, from the refits of its type to the resamples (each fit to
// SelectRows(obs, ResampleRows(...))).
std::vector<AxisUncertainty> SummariseResamples(const JointObservations& obs,
                                                const JointTypeFitResult& fit,
                                                const std::vector<JointAxes>& resampled);

}  // namespace handkin
