// Bone-pose conventions: centroid displacement (eq. 4) and relative motion (eqs. 7-8).
#include "core/geometry/rigid_transform.h"

#include <gtest/gtest.h>

#include "core/geometry/rotation.h"
#include "core/util/random.h"

namespace handkin {
namespace {

Eigen::Vector3d RandomVector(Rng& rng, double s) {
  return {rng.Uniform(-s, s), rng.Uniform(-s, s), rng.Uniform(-s, s)};
}

TEST(RigidTransform, CentroidFormRoundTrips) {
  Rng rng(31);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Matrix3d r = RandomRotation(rng);
    const Eigen::Vector3d c = RandomVector(rng, 300);
    const Eigen::Vector3d tc = RandomVector(rng, 30);
    const RigidTransform m = RigidTransform::FromCentroidDisplacement(r, tc, c);
    EXPECT_LT((m * c - (c + tc)).norm(), 1e-10);
    EXPECT_LT((m.CentroidDisplacement(c) - tc).norm(), 1e-10);
  }
}

TEST(RigidTransform, CompositionAndInverse) {
  Rng rng(32);
  const RigidTransform a{RandomRotation(rng), RandomVector(rng, 10)};
  const RigidTransform b{RandomRotation(rng), RandomVector(rng, 10)};
  const Eigen::Vector3d x = RandomVector(rng, 5);
  EXPECT_LT(((a * b) * x - a * (b * x)).norm(), 1e-12);
  EXPECT_LT((a.Inverse() * (a * x) - x).norm(), 1e-12);
}

TEST(RotationAboutLine, FixesThePointsOfTheLine) {
  Rng rng(33);
  const Eigen::Vector3d axis = RandomUnitVector(rng);
  const Eigen::Vector3d p = RandomVector(rng, 50);
  const RigidTransform m = RotationAboutLine(axis, p, 0.7);
  EXPECT_LT((m * (p + 3.0 * axis) - (p + 3.0 * axis)).norm(), 1e-12);
  EXPECT_NEAR(RotationAngle(m.rotation), 0.7, 1e-12);
}

TEST(RelativeMotionOf, IsTheDistalPoseSeenFromTheProximalBone) {
  // Eqs. 7-8 must equal composing the inverse proximal motion with the distal motion,
  // expressed at the distal centroid.
  Rng rng(34);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d cp = RandomVector(rng, 300), cd = RandomVector(rng, 300);
    const Eigen::Matrix3d rp = RandomRotation(rng), rd = RandomRotation(rng);
    const Eigen::Vector3d tp = RandomVector(rng, 20), td = RandomVector(rng, 20);
    const RigidTransform pp = RigidTransform::FromCentroidDisplacement(rp, tp, cp);
    const RigidTransform pd = RigidTransform::FromCentroidDisplacement(rd, td, cd);
    const RigidTransform rel = pp.Inverse() * pd;
    const RelativeMotion m = RelativeMotionOf(rp, tp, cp, rd, td, cd);
    EXPECT_LT(AngDist(m.rotation, rel.rotation), 1e-12);
    EXPECT_LT((m.centroid_displacement - rel.CentroidDisplacement(cd)).norm(), 1e-9);
  }
}

TEST(RelativeMotionOf, BonesMovingTogetherHaveNoRelativeMotion) {
  Rng rng(35);
  const RigidTransform hand{RandomRotation(rng), RandomVector(rng, 20)};
  const Eigen::Vector3d cp(10, 20, 30), cd(15, 60, 30);
  const RelativeMotion m = RelativeMotionOf(hand.rotation, hand.CentroidDisplacement(cp), cp,
                                            hand.rotation, hand.CentroidDisplacement(cd), cd);
  EXPECT_LT(RotationAngle(m.rotation), 1e-12);
  EXPECT_LT(m.centroid_displacement.norm(), 1e-10);
}

}  // namespace
}  // namespace handkin
