// The registration job's summary of bones flagged in most postures: what counts as needing
// review, and how many postures make "most".
#include "core/registration/review_summary.h"

#include <gtest/gtest.h>

#include <string>

namespace handkin {
namespace {

PoseRecord Pose(int posture, Bone bone, PoseStatus status, std::vector<std::string> flags = {}) {
  PoseRecord p;
  p.posture = "p" + std::to_string(posture);
  p.bone = bone;
  p.status = status;
  p.flags = std::move(flags);
  return p;
}

TEST(BonesFlaggedInMostPostures, NamesABoneFlaggedInMoreThanHalfOfItsPostures) {
  std::vector<PoseRecord> poses;
  for (int i = 1; i <= 6; ++i) {
    poses.push_back(Pose(i, Bone::kMC3, PoseStatus::kOk));
    // PD5: flagged in four of six, and registration found nothing in a fifth.
    poses.push_back(i <= 4   ? Pose(i, Bone::kPD5, PoseStatus::kFlagged, {"poor-fit"})
                    : i == 5 ? Pose(i, Bone::kPD5, PoseStatus::kDiscarded, {"no-estimate"})
                             : Pose(i, Bone::kPD5, PoseStatus::kOk));
    // PD4: flagged in three of six - half is not most.
    poses.push_back(Pose(i, Bone::kPD4, i <= 3 ? PoseStatus::kFlagged : PoseStatus::kOk));
  }
  const auto bones = BonesFlaggedInMostPostures(poses);
  ASSERT_EQ(bones.size(), 1u);
  EXPECT_EQ(bones[0].bone, Bone::kPD5);
  EXPECT_EQ(bones[0].needs_review, 5);
  EXPECT_EQ(bones[0].postures, 6);
}

TEST(BonesFlaggedInMostPostures, APersonsReviewSettlesAPose) {
  std::vector<PoseRecord> poses;
  for (int i = 1; i <= 6; ++i) {
    const PoseStatus s = i <= 2   ? PoseStatus::kReviewed
                         : i <= 4 ? PoseStatus::kDiscarded
                                  : PoseStatus::kFlagged;
    poses.push_back(Pose(i, Bone::kPD5, s,
                         s == PoseStatus::kDiscarded
                             ? std::vector<std::string>{"discarded-by-review"}
                             : std::vector<std::string>{"poor-fit"}));
  }
  EXPECT_TRUE(BonesFlaggedInMostPostures(poses).empty()) << "2 of 6 still to review";
}

TEST(BonesFlaggedInMostPostures, FewPosturesSayLittle) {
  std::vector<PoseRecord> poses;
  for (int i = 1; i <= 4; ++i) poses.push_back(Pose(i, Bone::kPD5, PoseStatus::kFlagged));
  EXPECT_TRUE(BonesFlaggedInMostPostures(poses).empty());
  ReviewSummaryOptions o;
  o.min_postures = 4;
  EXPECT_EQ(BonesFlaggedInMostPostures(poses, o).size(), 1u);
}

}  // namespace
}  // namespace handkin
