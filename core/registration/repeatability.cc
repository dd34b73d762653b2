#include "core/registration/repeatability.h"

#include <algorithm>

#include "core/geometry/rotation.h"

namespace handkin {
namespace {

void Add(RepeatabilityRow& row, const BonePoseEstimate& e) {
  const double r = RadToDeg(e.sigma_r), t = e.sigma_t;
  if (row.poses == 0) {
    row.sigma_r_min = row.sigma_r_max = r;
    row.sigma_t_min = row.sigma_t_max = t;
  }
  row.sigma_r_min = std::min(row.sigma_r_min, r);
  row.sigma_r_max = std::max(row.sigma_r_max, r);
  row.sigma_t_min = std::min(row.sigma_t_min, t);
  row.sigma_t_max = std::max(row.sigma_t_max, t);
  row.sigma_r_mean += r;
  row.sigma_t_mean += t;
  ++row.poses;
}

}  // namespace

std::vector<RepeatabilityRow> RepeatabilityTable(const std::vector<BonePoseEstimate>& poses) {
  std::vector<RepeatabilityRow> rows;
  RepeatabilityRow all;
  for (const auto& b : AllBones()) {
    RepeatabilityRow row;
    row.bone = b.bone;
    for (const auto& e : poses) {
      if (e.bone != b.bone || e.status == PoseStatus::kDiscarded) continue;
      Add(row, e);
      Add(all, e);
    }
    if (row.poses == 0) continue;
    row.sigma_r_mean /= row.poses;
    row.sigma_t_mean /= row.poses;
    rows.push_back(row);
  }
  if (all.poses > 0) {
    all.sigma_r_mean /= all.poses;
    all.sigma_t_mean /= all.poses;
    rows.push_back(all);
  }
  return rows;
}

}  // namespace handkin
