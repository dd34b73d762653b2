// The joint fit against the Cramer-Rao bound (tests/support/axis_bound.h): the bound is of
// the phantom's own kinematics, reduces to the closed form where only rotations inform it,
// and the model's estimator - each joint's type fitted by eq. 11 and eq. 13, then refined on
// rotations and translations together - comes within 30 % of it on every axis.
#include "tests/support/axis_bound.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <map>
#include <numbers>

#include "core/fitting/joint_fit.h"
#include "core/geometry/rotation.h"
#include "core/phantom/phantom.h"
#include "core/phantom/truth_poses.h"
#include "core/util/thread_pool.h"

namespace handkin {
namespace {

constexpr double kSigmaR = 1.5 * std::numbers::pi / 180,
                 kSigmaT = 0.15;  // per pose, the noise

const PhantomTruth& Truth() {
  static const PhantomTruth truth = [] {
    ThreadPool pool(0);
    PhantomOptions options;
    options.postures.count = 50;
    options.model.sdf_spacing_mm = 1.0;  // the poses do not depend on the surfaces' sampling
    return SimulateTruth(options, pool).value();
  }();
  return truth;
}

Eigen::Vector3d ReferencePointOf(Joint joint) {
  return JointReferencePoint(ObserveJoint(TruthPoses(Truth(), kSigmaR, kSigmaT), joint));
}

TEST(CramerRaoBound, IsOfThePhantomsOwnKinematicsForEveryJoint) {
  for (const JointTruth& t : Truth().joints) {
    const JointBound b =
        JointAxisBound(Truth(), t.joint, kSigmaR, kSigmaT, ReferencePointOf(t.joint));
    EXPECT_LT(b.model_mismatch, 1e-9) << NameOf(t.joint);
    ASSERT_EQ(b.axes.size(), t.axes.axes.size()) << NameOf(t.joint);
    for (const AxisBound& a : b.axes) {
      EXPECT_GT(a.direction_deg_rms, 0) << NameOf(t.joint);
      EXPECT_GT(a.position_mm_rms, 0) << NameOf(t.joint);
    }
  }
}

// With translations that carry nothing, a hinge's direction is known from its rotations
// alone: a tilt e turns posture j's rotation by |e| 2 sin(theta_j / 2) across it, so each of
// the tilt's two components has variance 1 / sum_j 3 w_r (2 - 2 cos theta_j), w_r = 1 /
// (2 sigma_r^2) for two bones' errors.
TEST(CramerRaoBound, OfAHingeFromRotationsAloneIsTheClosedForm) {
  for (const Joint joint : {Joint::kPIP2, Joint::kDIP5, Joint::kIP1}) {
    double information = 0;
    for (size_t j = 1; j < Truth().postures.size(); ++j) {
      const double theta = Truth().postures[j].coordinates[Index(joint)][0];
      information += 3 / (2 * kSigmaR * kSigmaR) * (2 - 2 * std::cos(theta));
    }
    const double closed_form_rms = RadToDeg(std::sqrt(2 / information));
    const JointBound b =
        JointAxisBound(Truth(), joint, kSigmaR, /*sigma_t=*/100.0, ReferencePointOf(joint));
    ASSERT_EQ(b.axes.size(), 1u);
    EXPECT_NEAR(b.axes[0].direction_deg_rms, closed_form_rms, 0.01 * closed_form_rms)
        << NameOf(joint);
    // The translations' information only adds to it.
    const JointBound both =
        JointAxisBound(Truth(), joint, kSigmaR, kSigmaT, ReferencePointOf(joint));
    EXPECT_LE(both.axes[0].direction_deg_rms, b.axes[0].direction_deg_rms) << NameOf(joint);
  }
}

// Over 100 noise draws the refined fit's RMS errors are those of an efficient estimator: no
// axis, direction or position, further than 1.3 times its bound (measured: at most 1.10 over
// 200 draws; the paper's two-stage fit alone reaches 3.6 on CMC1 and 1.4-1.7 on the IMC
// hinges).
TEST(CramerRaoBound, EveryRefinedAxisComesWithin30PercentOfIt) {
  constexpr int kDraws = 100;
  std::map<std::pair<Joint, size_t>, std::array<double, 2>> squares;  // deg^2, mm^2
  ThreadPool pool(0);
  std::vector<std::map<std::pair<Joint, size_t>, std::array<double, 2>>> draws(kDraws);
  pool.Run(kDraws, [&](int64_t d) {
    const PoseSet poses = NoisyTruthPoses(Truth(), kSigmaR, kSigmaT, static_cast<uint64_t>(d + 1));
    JointFitOptions o;
    o.loocv = false;
    for (const JointTruth& t : Truth().joints) {
      const JointObservations obs = ObserveJoint(poses, t.joint);
      const JointTypeFitResult fit = RefineJointType(obs, FitJointType(obs, t.axes.type, o), o);
      const Eigen::Vector3d at = JointReferencePoint(obs);
      for (size_t k = 0; k < t.axes.axes.size(); ++k) {
        const double deg =
            RadToDeg(AxisAngle(fit.axes.axes[k].direction, t.axes.axes[k].direction));
        const double mm = AxisOffsetNear(fit.axes.axes[k], t.axes.axes[k], at);
        draws[static_cast<size_t>(d)][{t.joint, k}] = {deg * deg, mm * mm};
      }
    }
  });
  for (const auto& draw : draws)
    for (const auto& [key, e] : draw) {
      squares[key][0] += e[0];
      squares[key][1] += e[1];
    }
  for (const JointTruth& t : Truth().joints) {
    const JointBound b =
        JointAxisBound(Truth(), t.joint, kSigmaR, kSigmaT, ReferencePointOf(t.joint));
    ASSERT_EQ(b.axes.size(), t.axes.axes.size());
    for (size_t k = 0; k < b.axes.size(); ++k) {
      const auto& s = squares[{t.joint, k}];
      EXPECT_LE(std::sqrt(s[0] / kDraws), 1.3 * b.axes[k].direction_deg_rms)
          << NameOf(t.joint) << " axis " << k;
      EXPECT_LE(std::sqrt(s[1] / kDraws), 1.3 * b.axes[k].position_mm_rms)
          << NameOf(t.joint) << " axis " << k;
    }
  }
}

}  // namespace
}  // namespace handkin
