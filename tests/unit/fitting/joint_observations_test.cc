// What a joint's fit sees: relative motions (eqs. 7-8) with the weights of eqs. 12 and 16.
#include "core/fitting/joint_observations.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/geometry/rotation.h"
#include "core/io/pose_set_json.h"

namespace handkin {
namespace {

BonePose Pose(const RigidTransform& motion, const Eigen::Vector3d& centroid, double sigma_r,
              double sigma_t, bool discarded = false) {
  BonePose p;
  p.motion = motion;
  p.centroid = centroid;
  p.sigma_r = sigma_r;
  p.sigma_t = sigma_t;
  p.discarded = discarded;
  return p;
}

TEST(JointObservations, RelativeMotionsWeightedByBothPosesConfidence) {
  const Eigen::Vector3d c_mc(0, 0, 0), c_pp(0, 40, 0);
  // The whole hand turns by 30 degrees about z; PP3 also flexes by 20 degrees about x through
  // the MCP3 head at (0, 25, 0).
  const RigidTransform hand = RotationAboutLine(Eigen::Vector3d::UnitZ(), {5, 5, 5}, 0.5236);
  const RigidTransform flex = RotationAboutLine(Eigen::Vector3d::UnitX(), {0, 25, 0}, 0.3491);
  PoseSet poses;
  poses.Add("p01", Bone::kMC3, Pose(hand, c_mc, 0.01, 0.1));
  poses.Add("p01", Bone::kPP3, Pose(hand * flex, c_pp, 0.02, 0.2));
  poses.Add("p02", Bone::kMC3, Pose(hand, c_mc, 0.01, 0.1));
  poses.Add("p02", Bone::kPP3, Pose(hand * flex, c_pp, 0.02, 0.2, /*discarded=*/true));
  poses.Add("p03", Bone::kMC3, Pose(hand, c_mc, 0.01, 0.1));  // PP3 not measured

  const JointObservations obs = ObserveJoint(poses, Joint::kMCP3);
  ASSERT_EQ(obs.rows.size(), 1u);  // p02's discarded and p03's missing pose are left out
  const JointObservation& row = obs.rows[0];
  EXPECT_EQ(row.posture, "p01");
  EXPECT_LT(AngDist(row.rotation, flex.rotation), 1e-12);
  EXPECT_LT((row.displacement - flex.CentroidDisplacement(c_pp)).norm(), 1e-9);
  EXPECT_NEAR(row.w_r, 1 / (0.01 * 0.01 + 0.02 * 0.02), 1e-6);  // eq. 12
  EXPECT_NEAR(row.w_t, 1 / (0.1 * 0.1 + 0.2 * 0.2), 1e-9);      // eq. 16

  WeightOptions unweighted;
  unweighted.use_weights = false;
  const JointObservation u = ObserveJoint(poses, Joint::kMCP3, unweighted).rows[0];
  // 1 degree weighs as much as 1 mm.
  EXPECT_NEAR(u.w_r * DegToRad(1) * DegToRad(1), u.w_t * 1.0, 1e-12);
}

TEST(PoseSet, JsonRoundTripKeepsPosesSigmasAndStatus) {
  PoseSet poses;
  const RigidTransform m = RotationAboutLine(Eigen::Vector3d(0, 0.6, 0.8), {1, 2, 3}, 0.7);
  poses.Add("p01", Bone::kMC3, Pose(m, {4, 5, 6}, DegToRad(1.5), 0.2));
  poses.Add("p01", Bone::kPP3, Pose(m, {7, 8, 9}, DegToRad(0.5), 0.1, true));
  PoseSet back;
  ASSERT_TRUE(AddPoseSetJson(PoseSetJson(poses), &back).ok());
  for (Bone b : {Bone::kMC3, Bone::kPP3}) {
    const BonePose* a = poses.Find("p01", b);
    const BonePose* r = back.Find("p01", b);
    ASSERT_NE(r, nullptr);
    EXPECT_LT(AngDist(a->motion.rotation, r->motion.rotation), 1e-9);
    EXPECT_LT((a->motion.translation - r->motion.translation).norm(), 1e-9);
    EXPECT_NEAR(a->sigma_r, r->sigma_r, 1e-12);
    EXPECT_NEAR(a->sigma_t, r->sigma_t, 1e-12);
    EXPECT_EQ(a->discarded, r->discarded);
  }
}

}  // namespace
}  // namespace handkin
