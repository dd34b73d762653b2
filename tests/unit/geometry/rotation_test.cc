// rot (eq. 10), angdist (eq. 2) and the conversions, on known values and as properties over
// many random rotations.
#include "core/geometry/rotation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/util/random.h"

namespace handkin {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(Rot, QuarterTurnAboutZCarriesXToY) {
  const Eigen::Matrix3d r = Rot(Eigen::Vector3d::UnitZ(), kPi / 2);
  EXPECT_TRUE((r * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-15));
  EXPECT_TRUE((r * Eigen::Vector3d::UnitZ()).isApprox(Eigen::Vector3d::UnitZ(), 1e-15));
}

TEST(Rot, MatchesAngleAxisForRandomAxesAndAngles) {
  Rng rng(1);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d a = RandomUnitVector(rng);
    const double q = rng.Uniform(-2 * kPi, 2 * kPi);
    const Eigen::Matrix3d expected = Eigen::AngleAxisd(q, a).toRotationMatrix();
    EXPECT_LT((Rot(a, q) - expected).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_TRUE(IsRotation(Rot(a, q), 1e-13));
  }
}

TEST(AngDist, EqualsTheAngleOfTheDifferenceRotation) {
  Rng rng(2);
  for (double theta : {0.0, 1e-9, 1e-4, 0.3, 1.0, 2.0, 3.0, kPi - 1e-7, kPi}) {
    const Eigen::Matrix3d r1 = RandomRotation(rng);
    const Eigen::Vector3d a = RandomUnitVector(rng);
    const Eigen::Matrix3d r2 = Rot(a, theta) * r1;
    EXPECT_NEAR(AngDist(r1, r2), theta, 1e-12 + 1e-12 * theta) << "theta " << theta;
    EXPECT_NEAR(AngDist(r2, r1), theta, 1e-12 + 1e-12 * theta);
  }
}

TEST(AngDist, AgreesWithTheArccosFormulaOfEquation2) {
  Rng rng(3);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Matrix3d r1 = RandomRotation(rng);
    const Eigen::Matrix3d r2 = RandomRotation(rng);
    const double c = std::clamp(0.5 * ((r2 * r1.inverse()).trace() - 1.0), -1.0, 1.0);
    const double paper = std::acos(c);
    // acos loses precision near 0 and pi; away from them both agree closely.
    if (paper > 0.01 && paper < kPi - 0.01) {
      EXPECT_NEAR(AngDist(r1, r2), paper, 1e-10);
    }
  }
}

TEST(AngDist, IsAMetric) {
  Rng rng(4);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Matrix3d a = RandomRotation(rng), b = RandomRotation(rng), c = RandomRotation(rng);
    EXPECT_LE(AngDist(a, c), AngDist(a, b) + AngDist(b, c) + 1e-12);
    // Invariant under left and right multiplication.
    EXPECT_NEAR(AngDist(c * a, c * b), AngDist(a, b), 1e-12);
    EXPECT_NEAR(AngDist(a * c, b * c), AngDist(a, b), 1e-12);
  }
}

TEST(Conversions, MatrixQuaternionMatrixRoundTrip) {
  Rng rng(5);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Matrix3d r = RandomRotation(rng);
    const Eigen::Vector4d q = QuaternionFromMatrix(r);
    EXPECT_NEAR(q.norm(), 1.0, 1e-14);
    EXPECT_GE(q[0], 0.0);
    EXPECT_LT((MatrixFromQuaternion(q) - r).cwiseAbs().maxCoeff(), 1e-14);
  }
}

TEST(Conversions, QuaternionIsTheConventionalWxyz) {
  // A quarter turn about z: (cos 45deg, 0, 0, sin 45deg).
  const Eigen::Vector4d q = QuaternionFromMatrix(Rot(Eigen::Vector3d::UnitZ(), kPi / 2));
  EXPECT_NEAR(q[0], std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(q[3], std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(q[1], 0.0, 1e-15);
}

TEST(Conversions, MatrixRotationVectorRoundTrip) {
  Rng rng(6);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Matrix3d r = RandomRotation(rng);
    const Eigen::Vector3d v = RotationVectorFromMatrix(r);
    EXPECT_LE(v.norm(), kPi + 1e-12);
    EXPECT_NEAR(v.norm(), RotationAngle(r), 1e-12);
    EXPECT_LT((MatrixFromRotationVector(v) - r).cwiseAbs().maxCoeff(), 1e-13);
  }
}

TEST(Conversions, RotationVectorMatrixRoundTripIncludingTinyAngles) {
  Rng rng(7);
  for (double scale : {1e-14, 1e-9, 1e-5, 0.1, 1.0, 3.0}) {
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector3d v = RandomUnitVector(rng) * scale * rng.Uniform(0.5, 1.0);
      const Eigen::Vector3d back = RotationVectorFromMatrix(MatrixFromRotationVector(v));
      EXPECT_LT((back - v).norm(), 1e-14 + 1e-12 * v.norm()) << "scale " << scale;
    }
  }
}

TEST(RandomRotation, FollowsTheHaarAngleDensity) {
  // Under the Haar measure the angle has density (1 - cos t) / pi, mean pi/2 + 2/pi, and
  // P(angle < pi/2) = (pi/2 - 1) / pi.
  Rng rng(8);
  const int n = 40000;
  double sum = 0;
  int below = 0;
  for (int i = 0; i < n; ++i) {
    const double t = RotationAngle(RandomRotation(rng));
    sum += t;
    below += t < kPi / 2;
  }
  EXPECT_NEAR(sum / n, kPi / 2 + 2 / kPi, 0.01);
  EXPECT_NEAR(static_cast<double>(below) / n, (kPi / 2 - 1) / kPi, 0.006);
}

TEST(ProjectToRotation, FixesReflectionsAndNoise) {
  Rng rng(9);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Matrix3d r = RandomRotation(rng);
    Eigen::Matrix3d noisy = r;
    for (int k = 0; k < 9; ++k) noisy(k / 3, k % 3) += rng.Normal(0, 1e-6);
    const Eigen::Matrix3d p = ProjectToRotation(noisy);
    EXPECT_TRUE(IsRotation(p, 1e-12));
    EXPECT_LT(AngDist(p, r), 1e-5);
  }
  EXPECT_TRUE(IsRotation(ProjectToRotation(-Eigen::Matrix3d::Identity()), 1e-12));
}

}  // namespace
}  // namespace handkin
