#include "core/registration/review_summary.h"

#include <array>

namespace handkin {

std::vector<BoneFlagCount> BonesFlaggedInMostPostures(const std::vector<PoseRecord>& poses,
                                                      const ReviewSummaryOptions& o) {
  std::array<BoneFlagCount, kBoneCount> counts{};
  for (const PoseRecord& p : poses) {
    BoneFlagCount& c = counts[Index(p.bone)];
    c.bone = p.bone;
    ++c.postures;
    const bool unanswered = p.status == PoseStatus::kDiscarded && !p.HasFlag("discarded-by-review");
    c.needs_review += p.status == PoseStatus::kFlagged || unanswered;
  }
  std::vector<BoneFlagCount> out;
  for (const BoneFlagCount& c : counts) {
    if (c.postures >= o.min_postures && c.needs_review > o.min_share * c.postures) out.push_back(c);
  }
  return out;
}

}  // namespace handkin
