// The modelled motion of a joint (eqs. 9, 14, 15).
#include "core/kinematics/joint_axes.h"

#include <gtest/gtest.h>

#include "core/geometry/rotation.h"
#include "core/util/random.h"

namespace handkin {
namespace {

TEST(JointTypes, EightTypesSimplestFirst) {
  ASSERT_EQ(AllJointTypes().size(), 8u);
  const char* names[] = {"1a", "2cia", "2oia", "2ia", "2ona", "2na", "3oia", "3ona"};
  const int dofs[] = {1, 1, 2, 2, 2, 2, 3, 3};
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(AllJointTypes()[i]->name, names[i]);
    EXPECT_EQ(AllJointTypes()[i]->dof, dofs[i]);
    EXPECT_EQ(JointTypeFromName(names[i]), AllJointTypes()[i]->type);
  }
  EXPECT_FALSE(JointTypeFromName("2x").has_value());
}

// Each type's entry (core/kinematics/joint_types/) is consistent with itself: the rules the
// fit and the exporter read from it agree with its geometry.
TEST(JointTypes, EachEntryOwnsConsistentRules) {
  const Eigen::Matrix3d principal = Eigen::Matrix3d::Identity();
  for (int i = 0; i < kJointTypeCount; ++i) {
    const JointTypeInfo& t = *AllJointTypes()[i];
    SCOPED_TRACE(std::string(t.name));
    EXPECT_EQ(static_cast<int>(t.type), i) << "the table is in JointType's order";
    EXPECT_EQ(&InfoOf(t.type), &t);
    EXPECT_FALSE(t.display_name.empty());
    EXPECT_LE(t.dof, t.axes);
    EXPECT_EQ(t.dof < t.axes, t.coupled) << "only a coupled type has fewer coordinates than axes";
    // A frame of axes must be orthogonal; a free, oblique type must not claim to be.
    if (t.parametrisation == AxisParametrisation::kOrthonormalFrame) {
      EXPECT_TRUE(t.orthogonal);
    }
    if (!t.orthogonal) {
      EXPECT_EQ(t.parametrisation, AxisParametrisation::kFreeAxes);
    }
    // OpenSim: one axis a pin, axes through one point one custom joint, others a chain.
    const OsimJoint expected = t.axes == 1      ? OsimJoint::kPinJoint
                               : t.intersecting ? OsimJoint::kCustomJoint
                                                : OsimJoint::kJointChain;
    EXPECT_EQ(t.osim, expected);
    // Only axes that need not meet can leave the rotations' frame undecided.
    if (t.frame_from_translations) {
      EXPECT_FALSE(t.intersecting);
    }
    const auto starts = t.starts(principal);
    ASSERT_FALSE(starts.empty());
    for (const auto& start : starts) {
      ASSERT_EQ(static_cast<int>(start.size()), t.axes);
      for (const Eigen::Vector3d& axis : start) EXPECT_NEAR(axis.norm(), 1.0, 1e-12);
    }
  }
}

TEST(JointAxes, RotationIsEquation9) {
  Rng rng(41);
  JointAxes j;
  j.type = JointType::k3oia;
  for (int k = 0; k < 3; ++k) j.axes.push_back({RandomUnitVector(rng), Eigen::Vector3d::Zero()});
  const std::vector<double> q = {0.3, -0.7, 1.1};
  const Eigen::Matrix3d expected = Rot(j.axes[0].direction, q[0]) * Rot(j.axes[1].direction, q[1]) *
                                   Rot(j.axes[2].direction, q[2]);
  EXPECT_LT((j.Rotation(q) - expected).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT(AngDist(j.Motion(q).rotation, expected), 1e-12);
}

TEST(JointAxes, IntersectingAxesDisplaceTheCentroidByEquation14) {
  Rng rng(42);
  JointAxes j;
  j.type = JointType::k2ia;
  const Eigen::Vector3d p(10, -20, 30);
  j.axes = {{RandomUnitVector(rng), p}, {RandomUnitVector(rng), p}};
  const Eigen::Vector3d cd(40, 5, -3);
  const std::vector<double> q = {0.8, -0.4};
  const Eigen::Matrix3d r = j.Rotation(q);
  const Eigen::Vector3d eq14 = r * (cd - p) + p - cd;
  EXPECT_LT((j.Motion(q).CentroidDisplacement(cd) - eq14).norm(), 1e-12);
}

TEST(JointAxes, NonIntersectingAxesDisplaceTheCentroidByEquation15) {
  Rng rng(43);
  JointAxes j;
  j.type = JointType::k3ona;
  for (int k = 0; k < 3; ++k) {
    j.axes.push_back({RandomUnitVector(rng),
                      Eigen::Vector3d(rng.Uniform(-9, 9), rng.Uniform(-9, 9), rng.Uniform(-9, 9))});
  }
  const Eigen::Vector3d cd(40, 5, -3);
  const std::vector<double> q = {0.5, 0.2, -0.9};
  std::vector<Eigen::Matrix3d> prefix = {Eigen::Matrix3d::Identity()};
  for (int k = 0; k < 3; ++k) prefix.push_back(prefix.back() * Rot(j.axes[k].direction, q[k]));
  Eigen::Vector3d eq15 = prefix[3] * cd - cd;
  for (int k = 0; k < 3; ++k) eq15 += (prefix[k] - prefix[k + 1]) * j.axes[k].point;
  EXPECT_LT((j.Motion(q).CentroidDisplacement(cd) - eq15).norm(), 1e-12);
}

TEST(JointAxes, CoupledHingeTurnsItsSecondAxisByCTimesQ) {
  JointAxes j;
  j.type = JointType::k2cia;
  j.coupling = 0.25;
  j.axes = {{Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero()},
            {Eigen::Vector3d::UnitY(), Eigen::Vector3d::Zero()}};
  const std::vector<double> q = {0.4};
  EXPECT_EQ(j.AxisAngles(q), (std::vector<double>{0.4, 0.1}));
  EXPECT_LT(
      (j.Rotation(q) - Rot(Eigen::Vector3d::UnitZ(), 0.4) * Rot(Eigen::Vector3d::UnitY(), 0.1))
          .norm(),
      1e-14);
}

}  // namespace
}  // namespace handkin
