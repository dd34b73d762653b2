// The mean rotation of eq. 3.
#include "core/geometry/rotation_mean.h"

#include <gtest/gtest.h>

#include <vector>

#include "core/geometry/rotation.h"
#include "core/util/random.h"

namespace handkin {
namespace {

TEST(MeanRotation, OfRotationsSymmetricAboutAKnownOneIsThatOne) {
  Rng rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Matrix3d center = RandomRotation(rng);
    std::vector<Eigen::Matrix3d> rotations;
    for (int k = 0; k < 10; ++k) {
      const Eigen::Vector3d a = RandomUnitVector(rng);
      const double t = rng.Uniform(0.0, 1.2);
      rotations.push_back(center * Rot(a, t));
      rotations.push_back(center * Rot(a, -t));
    }
    const RotationMean mean = MeanRotation(rotations);
    EXPECT_TRUE(mean.converged);
    EXPECT_LT(AngDist(mean.rotation, center), 1e-10);
  }
}

TEST(MeanRotation, MinimisesTheSumOfSquaredAngularDistances) {
  Rng rng(12);
  const Eigen::Matrix3d center = RandomRotation(rng);
  std::vector<Eigen::Matrix3d> rotations;
  std::vector<double> weights;
  for (int k = 0; k < 30; ++k) {
    rotations.push_back(center *
                        MatrixFromRotationVector(Eigen::Vector3d(
                            rng.Normal(0, 0.3), rng.Normal(0, 0.1), rng.Normal(0.2, 0.2))));
    weights.push_back(rng.Uniform(0.2, 3.0));
  }
  const Eigen::Matrix3d mean = MeanRotation(rotations, weights).rotation;
  auto cost = [&](const Eigen::Matrix3d& r) {
    double c = 0;
    for (size_t i = 0; i < rotations.size(); ++i) {
      c += weights[i] * std::pow(AngDist(r, rotations[i]), 2);
    }
    return c;
  };
  const double best = cost(mean);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Matrix3d nearby = mean * MatrixFromRotationVector(RandomUnitVector(rng) * 1e-3);
    EXPECT_GE(cost(nearby), best);
  }
  // The chordal mean it starts from is close but not the minimiser.
  EXPECT_GT(cost(ChordalMeanRotation(rotations, weights)), best);
}

TEST(MeanRotation, WeightedMeanOfTwoRotationsAboutOneAxisAveragesTheirAngles) {
  const Eigen::Vector3d a = Eigen::Vector3d(1, 2, 2).normalized();
  const std::vector<Eigen::Matrix3d> rotations = {Rot(a, 0.2), Rot(a, 1.0)};
  const std::vector<double> weights = {3.0, 1.0};
  const Eigen::Matrix3d mean = MeanRotation(rotations, weights).rotation;
  EXPECT_LT(AngDist(mean, Rot(a, (3.0 * 0.2 + 1.0 * 1.0) / 4.0)), 1e-12);
}

TEST(MeanRotation, OfOneRotationIsItself) {
  Rng rng(13);
  const Eigen::Matrix3d r = RandomRotation(rng);
  const std::vector<Eigen::Matrix3d> one = {r};
  EXPECT_LT(AngDist(MeanRotation(one).rotation, r), 1e-14);
}

}  // namespace
}  // namespace handkin
