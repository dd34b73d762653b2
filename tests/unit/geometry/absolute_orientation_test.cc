// Horn's closed-form absolute orientation, three points and n points.
#include "core/geometry/absolute_orientation.h"

#include <gtest/gtest.h>

#include <vector>

#include "core/geometry/rotation.h"
#include "core/util/random.h"

namespace handkin {
namespace {

RigidTransform RandomMotion(Rng& rng) {
  return {RandomRotation(rng),
          Eigen::Vector3d(rng.Uniform(-50, 50), rng.Uniform(-50, 50), rng.Uniform(-50, 50))};
}

Eigen::Vector3d RandomPoint(Rng& rng, double scale) {
  return {rng.Uniform(-scale, scale), rng.Uniform(-scale, scale), rng.Uniform(-scale, scale)};
}

TEST(AlignThreePoints, RecoversAnExactMotion) {
  Rng rng(21);
  for (int i = 0; i < 2000; ++i) {
    const RigidTransform truth = RandomMotion(rng);
    std::array<Eigen::Vector3d, 3> x, y;
    for (int k = 0; k < 3; ++k) {
      x[k] = RandomPoint(rng, 20);
      y[k] = truth * x[k];
    }
    const auto got = AlignThreePoints(x, y);
    ASSERT_TRUE(got.has_value());
    EXPECT_LT(AngDist(got->rotation, truth.rotation), 1e-9);
    EXPECT_LT((got->translation - truth.translation).norm(), 1e-8);
  }
}

TEST(AlignThreePoints, IsTheLeastSquaresSolutionForNoisyTriangles) {
  // Horn's n-point method minimises the same cost; on three noisy points both must agree.
  Rng rng(22);
  for (int i = 0; i < 2000; ++i) {
    const RigidTransform truth = RandomMotion(rng);
    std::array<Eigen::Vector3d, 3> x, y;
    for (int k = 0; k < 3; ++k) {
      x[k] = RandomPoint(rng, 20);
      y[k] = truth * x[k] +
             Eigen::Vector3d(rng.Normal(0, 0.5), rng.Normal(0, 0.5), rng.Normal(0, 0.5));
    }
    const auto three = AlignThreePoints(x, y);
    const auto general = AlignPoints(x, y);
    ASSERT_TRUE(three && general);
    EXPECT_LT(AngDist(three->rotation, general->rotation), 1e-7);
    EXPECT_LT((three->translation - general->translation).norm(), 1e-6);
  }
}

TEST(AlignThreePoints, RefusesCollinearPoints) {
  const std::array<Eigen::Vector3d, 3> line = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 1, 1),
                                               Eigen::Vector3d(3, 3, 3)};
  const std::array<Eigen::Vector3d, 3> ok = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0),
                                             Eigen::Vector3d(0, 1, 0)};
  EXPECT_FALSE(AlignThreePoints(line, ok).has_value());
  EXPECT_FALSE(AlignThreePoints(ok, line).has_value());
}

TEST(AlignPoints, RecoversAKnownMotionFromNoisyPoints) {
  Rng rng(23);
  for (int trial = 0; trial < 100; ++trial) {
    const RigidTransform truth = RandomMotion(rng);
    std::vector<Eigen::Vector3d> x, y;
    for (int k = 0; k < 200; ++k) {
      x.push_back(RandomPoint(rng, 15));
      y.push_back(truth * x.back() +
                  Eigen::Vector3d(rng.Normal(0, 0.1), rng.Normal(0, 0.1), rng.Normal(0, 0.1)));
    }
    const auto got = AlignPoints(x, y);
    ASSERT_TRUE(got.has_value());
    // 200 points spread over +-15 mm with 0.1 mm noise: about 0.06 deg rms, 0.12 at worst
    // over 100 trials.
    EXPECT_LT(RadToDeg(AngDist(got->rotation, truth.rotation)), 0.2);
    EXPECT_LT((got->translation - truth.translation).norm(), 0.5);
  }
}

TEST(AlignPoints, ZeroWeightsIgnoreOutliers) {
  Rng rng(24);
  const RigidTransform truth = RandomMotion(rng);
  std::vector<Eigen::Vector3d> x, y;
  std::vector<double> w;
  for (int k = 0; k < 50; ++k) {
    x.push_back(RandomPoint(rng, 10));
    const bool outlier = k % 5 == 0;
    y.push_back(outlier ? RandomPoint(rng, 100) : truth * x.back());
    w.push_back(outlier ? 0.0 : 1.0);
  }
  const auto got = AlignPoints(x, y, w);
  ASSERT_TRUE(got.has_value());
  EXPECT_LT(AngDist(got->rotation, truth.rotation), 1e-10);
}

TEST(AlignPoints, RefusesTooFewOrCollinearPoints) {
  const std::vector<Eigen::Vector3d> two = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0)};
  EXPECT_FALSE(AlignPoints(two, two).has_value());
  std::vector<Eigen::Vector3d> line;
  for (int k = 0; k < 10; ++k) line.push_back(Eigen::Vector3d(k, 2 * k, 3 * k));
  EXPECT_FALSE(AlignPoints(line, line).has_value());
}

}  // namespace
}  // namespace handkin
