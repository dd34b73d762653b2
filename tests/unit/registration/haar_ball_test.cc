// The clustering parametrisation: uniform rotations become a uniform density in the ball.
#include "core/geometry/haar_ball.h"

#include <gtest/gtest.h>

#include "core/geometry/rotation.h"
#include "core/util/random.h"

namespace handkin {
namespace {

TEST(HaarBall, UniformRotationsFillTheBallUniformly) {
  // For a uniform density in the unit ball |r|^3 is uniform on [0, 1]: mean 1/2, and a
  // quarter of the points lie within radius 0.63 (0.63^3 = 1/4).
  Rng rng(51);
  const int n = 40000;
  double sum = 0;
  int inner = 0;
  for (int i = 0; i < n; ++i) {
    const double r = HaarBallFromRotation(RandomRotation(rng)).norm();
    ASSERT_LE(r, 1.0 + 1e-12);
    sum += r * r * r;
    inner += r < std::cbrt(0.25);
  }
  EXPECT_NEAR(sum / n, 0.5, 0.01);
  EXPECT_NEAR(static_cast<double>(inner) / n, 0.25, 0.01);
}

TEST(HaarBall, PlainRotationVectorsWouldNotBeUniform) {
  // The reason for the map: |theta n / pi|^3 is far from uniform for random rotations.
  Rng rng(52);
  double sum = 0;
  for (int i = 0; i < 20000; ++i) sum += std::pow(RotationAngle(RandomRotation(rng)) / M_PI, 3);
  EXPECT_GT(std::abs(sum / 20000 - 0.5), 0.05);
}

TEST(HaarBall, RoundTrips) {
  Rng rng(53);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Matrix3d r = RandomRotation(rng);
    EXPECT_LT(AngDist(RotationFromHaarBall(HaarBallFromRotation(r)), r), 1e-9);
  }
  const Eigen::Matrix3d tiny = Rot(Eigen::Vector3d::UnitX(), 1e-7);
  EXPECT_LT(AngDist(RotationFromHaarBall(HaarBallFromRotation(tiny)), tiny), 1e-12);
  EXPECT_LT(AngDist(RotationFromHaarBall(Eigen::Vector3d::Zero()), Eigen::Matrix3d::Identity()),
            1e-15);
}

TEST(HaarBall, IsTheRotationVectorScaledToTheCubeRootOfTheHaarMeasure) {
  // The definition, r = v / |v| * cbrt((t - sin t) / pi) with t = |v| the angle, against the
  // quaternion shortcut the clustering uses, from near the identity to near a half turn.
  Rng rng(54);
  for (double angle : {1e-6, 1e-3, 0.01, 0.5, 2.0, 3.0, M_PI - 1e-6}) {
    for (int i = 0; i < 50; ++i) {
      const Eigen::Vector3d v = RandomUnitVector(rng) * angle;
      const double t = v.norm();
      const double f = t < 1e-3 ? t * t * t / 6.0 - std::pow(t, 5) / 120.0 : t - std::sin(t);
      const Eigen::Vector3d expected = v / t * std::cbrt(f / M_PI);
      const Eigen::Vector3d r = HaarBallFromRotation(MatrixFromRotationVector(v));
      // Relative: the reference's t - sin t itself loses some ten digits near t = 1e-3.
      EXPECT_LT((r - expected).norm(), 1e-9 * expected.norm()) << "angle " << angle;
    }
  }
  // The identity is the centre; a half turn (w = 0, either sign of the axis) is the surface.
  EXPECT_EQ(HaarBallFromRotation(Eigen::Matrix3d::Identity()).norm(), 0.0);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d axis = RandomUnitVector(rng);
    const Eigen::Vector3d r = HaarBallFromRotation(Rot(axis, M_PI));
    EXPECT_NEAR(r.norm(), 1.0, 1e-12);
    EXPECT_NEAR(std::abs(r.dot(axis)), 1.0, 1e-12);
  }
}

}  // namespace
}  // namespace handkin
