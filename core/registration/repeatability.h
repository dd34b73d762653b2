// The repeatability table of the paper (Table I): per bone, the minimum, maximum and mean
// over postures of sigma_r (eq. 5) and sigma_t (eq. 6), and the same over all bones.
#pragma once

#include <optional>
#include <vector>

#include "core/registration/registration.h"

namespace handkin {

struct RepeatabilityRow {
  std::optional<Bone> bone;  // nullopt: all bones
  int poses = 0;
  double sigma_r_min = 0, sigma_r_max = 0, sigma_r_mean = 0;  // degrees
  double sigma_t_min = 0, sigma_t_max = 0, sigma_t_mean = 0;  // mm
};

// Discarded poses are left out. Rows in bone order, the "all" row last.
std::vector<RepeatabilityRow> RepeatabilityTable(const std::vector<BonePoseEstimate>& poses);

}  // namespace handkin
