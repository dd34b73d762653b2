// How the registration job reads image-only postures: in batches no wider than the worker's
// threads and no heavier than its memory budget, every posture in exactly one batch.
#include <gtest/gtest.h>

#include "server/service/jobs/image_postures.h"

namespace handkin {
namespace {

using Batches = std::vector<std::pair<size_t, size_t>>;

TEST(ImageBatches, AreAsWideAsTheThreadsWhereTheImagesFit) {
  EXPECT_EQ(ImageBatches({10, 10, 10, 10, 10}, 2, 1000), (Batches{{0, 2}, {2, 4}, {4, 5}}));
  EXPECT_EQ(ImageBatches({10, 10, 10}, 8, 1000), (Batches{{0, 3}}));
}

TEST(ImageBatches, HoldNoMoreThanTheBudgetTogether) {
  // Four threads, room for 25: the two of 10, then the 20 with the 5, then the last two.
  EXPECT_EQ(ImageBatches({10, 10, 20, 5, 10, 10}, 4, 25), (Batches{{0, 2}, {2, 4}, {4, 6}}));
}

TEST(ImageBatches, ReadAnImageLargerThanTheBudgetAlone) {
  EXPECT_EQ(ImageBatches({50, 5, 5}, 4, 20), (Batches{{0, 1}, {1, 3}}));
  EXPECT_EQ(ImageBatches({5, 50}, 4, 20), (Batches{{0, 1}, {1, 2}}));
  EXPECT_TRUE(ImageBatches({}, 4, 20).empty());
}

TEST(ImageBatches, TheDefaultBudgetHoldsAFineScanForEachOfTwoThreads) {
  // A hand at (0.38 mm)^3: about 300 x 220 x 560 voxels, 148 MB as float.
  const int64_t fine = int64_t{300} * 220 * 560 * 4;
  EXPECT_EQ(ImageBatches({fine, fine}, 2, kImageBatchBytes), (Batches{{0, 2}}));
  EXPECT_LE(static_cast<int64_t>(
                ImageBatches(std::vector<int64_t>(64, fine), 64, kImageBatchBytes)[0].second) *
                fine,
            kImageBatchBytes);
}

}  // namespace
}  // namespace handkin
