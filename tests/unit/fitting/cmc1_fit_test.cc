// CMC1, the thumb's saddle joint: in a real hand two axes that neither meet nor stand at
// right angles (Section III-D), the hardest fit of the hand. Phantoms whose CMC1 is 2na
// (oblique by 25 degrees, axes 9 mm apart), 2ona (orthogonal, 9 mm apart) or 2oia (orthogonal,
// intersecting), with a registration's error on every pose: each is found as what it is, by
// BIC, and its axes lie inside their 95 % regions. (The limits rule takes the simplest type
// within the limits, as it should: at 3 deg / 1.5 mm a 2na CMC1 is explained by 2ona, at the
// intermediate preset every one of them by 2oia.)
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cstdio>

#include "core/fitting/hand_fit.h"
#include "core/geometry/rotation.h"
#include "core/phantom/phantom.h"
#include "core/phantom/truth_poses.h"
#include "core/util/thread_pool.h"

namespace handkin {
namespace {

class Cmc1Fit : public ::testing::TestWithParam<JointType> {};

TEST_P(Cmc1Fit, FindsTheTrueStructureWithItsAxesInsideTheirRegions) {
  const JointType truth_type = GetParam();
  ThreadPool pool;
  PhantomOptions options;
  options.model.sdf_spacing_mm = 1.0;  // the poses do not depend on it
  options.model.types[Index(Joint::kCMC1)] = truth_type;
  const PhantomTruth truth = SimulateTruth(options, pool).value();
  const JointTruth* t = nullptr;
  for (const JointTruth& j : truth.joints)
    if (j.joint == Joint::kCMC1) t = &j;
  ASSERT_NE(t, nullptr);
  ASSERT_EQ(t->axes.type, truth_type);

  HandFitOptions o;
  o.selection = Selection::kBic;
  o.excluded.fill(true);
  o.excluded[Index(Joint::kCMC1)] = false;
  int found = 0, inside = 0, judged = 0;
  const int seeds = 3;
  for (int seed = 1; seed <= seeds; ++seed) {
    const PoseSet poses =
        NoisyTruthPoses(truth, DegToRad(1.5), 0.15, static_cast<uint64_t>(60 + seed));
    const HandFit fit = FitHand(poses, o, pool, NoProgress()).value();
    const JointModel& m = fit.joints[Index(Joint::kCMC1)];
    ASSERT_TRUE(m.fitted);
    found += m.type == truth_type;
    if (m.type != truth_type) continue;
    const JointTypeFitResult& s = m.selected();
    ASSERT_EQ(s.uncertainty.size(), s.axes.axes.size());
    const Eigen::Vector3d at = JointReferencePoint(ObserveJoint(poses, Joint::kCMC1));
    for (size_t k = 0; k < s.axes.axes.size(); ++k) {
      const double deg = RadToDeg(AxisAngle(s.axes.axes[k].direction, t->axes.axes[k].direction));
      const double mm = AxisOffsetNear(s.axes.axes[k], t->axes.axes[k], at);
      std::printf("%s seed %d axis %zu: %.2f deg (cone %.2f), %.2f mm (radius %.2f)\n",
                  std::string(NameOf(truth_type)).c_str(), seed, k, deg,
                  s.uncertainty[k].direction_deg_95, mm, s.uncertainty[k].position_mm_95);
      ++judged;
      inside += deg <= s.uncertainty[k].direction_deg_95 && mm <= s.uncertainty[k].position_mm_95;
    }
  }
  EXPECT_EQ(found, seeds) << NameOf(truth_type) << " found as itself";
  EXPECT_GE(inside, judged - 1) << "axes inside their 95 % cone and radius";
}

INSTANTIATE_TEST_SUITE_P(TrueTypes, Cmc1Fit,
                         ::testing::Values(JointType::k2na, JointType::k2ona, JointType::k2oia),
                         [](const auto& p) { return std::string(NameOf(p.param)); });

}  // namespace
}  // namespace handkin
