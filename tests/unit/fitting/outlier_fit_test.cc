// Postures registration got wrong must not decide a joint's type (joint_fit.h's outlier test).
// The phantom's 50 postures with registration-like noise (1.5 deg, 0.15 mm per pose), and the
// same poses with three postures corrupted the way a registration fails on small bones: the
// thumb's phalanges and the little finger's distal phalanx turned 25-35 degrees about a random
// axis through their centroid, reported with the usual confidence. The type chosen from the 50
// must be the type chosen from the 47 clean ones.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <memory>

#include "core/fitting/hand_fit.h"
#include "core/geometry/rotation.h"
#include "core/phantom/phantom.h"
#include "core/phantom/truth_poses.h"
#include "core/util/random.h"
#include "core/util/thread_pool.h"

namespace handkin {
namespace {

const std::vector<Bone> kCorruptedBones = {Bone::kPP1, Bone::kPD1, Bone::kPD5};

struct Fixture {
  PhantomTruth truth;
  std::vector<std::string> corrupted;  // posture names
  HandFit clean;                       // the 47 clean postures
  HandFit robust;                      // all 50, outlier test on (the default)
  HandFit plain;                       // all 50, every posture counted
};

// Every pose of `poses` but those of the `left` postures.
PoseSet Without(const PoseSet& poses, const std::vector<std::string>& left) {
  PoseSet out;
  for (const std::string& p : poses.postures()) {
    if (std::find(left.begin(), left.end(), p) != left.end()) continue;
    for (const BoneInfo& b : AllBones())
      if (const BonePose* pose = poses.Find(p, b.bone)) out.Add(p, b.bone, *pose);
  }
  return out;
}

// The corrupted bones of the `bad` postures turned by 25-35 degrees about a random axis through
// their centroids.
PoseSet Corrupted(const PoseSet& poses, const std::vector<std::string>& bad) {
  PoseSet out = poses;
  Rng rng(2026);
  for (const std::string& p : bad) {
    for (Bone b : kCorruptedBones) {
      BonePose pose = *poses.Find(p, b);
      const Eigen::Vector3d axis =
          Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
      const double angle = DegToRad(25 + 10 * rng.Uniform());
      const Eigen::Vector3d tc = pose.motion.CentroidDisplacement(pose.centroid);
      pose.motion = RigidTransform::FromCentroidDisplacement(
          Rot(axis, angle) * pose.motion.rotation, tc, pose.centroid);
      out.Add(p, b, pose);
    }
  }
  return out;
}

const Fixture& F() {
  static const std::unique_ptr<Fixture> f = [] {
    auto fx = std::make_unique<Fixture>();
    ThreadPool pool;
    PhantomOptions options;
    options.model.sdf_spacing_mm = 1.0;  // the poses do not depend on it
    fx->truth = SimulateTruth(options, pool).value();
    const PoseSet noisy = NoisyTruthPoses(fx->truth, DegToRad(1.5), 0.15, 11);
    const std::vector<std::string>& postures = noisy.postures();
    fx->corrupted = {postures[7], postures[23], postures[41]};
    HandFitOptions o = HandFitOptions::Preset("intermediate").value();
    o.joint.loocv = false;
    o.bootstrap.resamples = 0;
    fx->clean = FitHand(Without(noisy, fx->corrupted), o, pool, NoProgress()).value();
    const PoseSet bad = Corrupted(noisy, fx->corrupted);
    fx->robust = FitHand(bad, o, pool, NoProgress()).value();
    o.joint.outliers.enabled = false;
    fx->plain = FitHand(bad, o, pool, NoProgress()).value();
    return fx;
  }();
  return *f;
}

bool LeftOut(const JointTypeFitResult& fit, const std::string& posture) {
  return std::any_of(fit.left_out.begin(), fit.left_out.end(),
                     [&](const LeftOutPosture& p) { return p.posture == posture; });
}

TEST(OutlierTest, ThreeCorruptedPosturesLeaveTheTypesOfTheCleanOnes) {
  for (const JointModel& m : F().robust.joints)
    EXPECT_EQ(m.type, F().clean.joints[Index(m.joint)].type) << NameOf(m.joint);
  EXPECT_EQ(F().robust.dof, F().clean.dof);
}

TEST(OutlierTest, WithoutItTheCorruptionChangesTypes) {
  // The corruption is one that matters: counted, it makes joints more complex.
  EXPECT_GT(F().plain.dof, F().clean.dof);
  std::string changed;
  for (const JointModel& m : F().plain.joints) {
    const JointType clean = F().clean.joints[Index(m.joint)].type;
    if (m.type != clean)
      changed += std::string(" ") + std::string(NameOf(m.joint)) + " " +
                 std::string(NameOf(clean)) + "->" + std::string(NameOf(m.type));
  }
  std::printf("DoF: 47 clean %d, 50 with 3 corrupted %d (outlier test) / %d (every posture):%s\n",
              F().clean.dof, F().robust.dof, F().plain.dof, changed.c_str());
}

TEST(OutlierTest, TheJointsOfTheCorruptedBonesLeaveThemOutAndSayWhy) {
  for (Joint j : {Joint::kMCP1, Joint::kIP1, Joint::kDIP5}) {
    const JointTypeFitResult& s = F().robust.joints[Index(j)].selected();
    for (const std::string& p : F().corrupted) {
      EXPECT_TRUE(LeftOut(s, p)) << NameOf(j) << " " << p;
    }
    for (const LeftOutPosture& p : s.left_out) {
      EXPECT_GT(p.rot_deg, 10) << NameOf(j) << " " << p.posture;
      EXPECT_NE(p.reason.find("median"), std::string::npos) << p.reason;
    }
    // Left out of the fit, not out of the model: the posture still has its coordinates.
    const size_t row = static_cast<size_t>(
        std::find(s.postures.begin(), s.postures.end(), F().corrupted[0]) - s.postures.begin());
    ASSERT_LT(row, s.postures.size());
    EXPECT_FALSE(s.inlier[row]);
    EXPECT_EQ(s.angles[row].size(), static_cast<size_t>(InfoOf(s.type).dof));
  }
}

TEST(OutlierTest, JointsTheCorruptionDoesNotTouchLeaveAlmostNothingOut) {
  // Clean joints keep their postures: the test is not a trim of the worst tenth.
  int left = 0, total = 0;
  for (const JointModel& m : F().robust.joints) {
    const Joint j = m.joint;
    if (j == Joint::kCMC1 || j == Joint::kMCP1 || j == Joint::kIP1 || j == Joint::kDIP5) continue;
    left += static_cast<int>(m.selected().left_out.size());
    total += static_cast<int>(m.selected().postures.size());
  }
  EXPECT_LE(left, total / 100) << left << " of " << total;
}

TEST(OutlierTest, TheAxesFollowTheCleanPosturesNotTheCorruptedOnes) {
  for (Joint j : {Joint::kIP1, Joint::kDIP5}) {
    const JointTypeFitResult& robust = F().robust.joints[Index(j)].selected();
    const JointTypeFitResult& clean = F().clean.joints[Index(j)].selected();
    ASSERT_EQ(robust.type, clean.type);
    for (size_t k = 0; k < robust.axes.axes.size(); ++k) {
      EXPECT_LT(RadToDeg(AxisAngle(robust.axes.axes[k].direction, clean.axes.axes[k].direction)),
                0.5)
          << NameOf(j) << " axis " << k;
    }
  }
}

}  // namespace
}  // namespace handkin
