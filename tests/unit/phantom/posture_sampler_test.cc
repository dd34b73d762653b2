// The phantom's postures cover every joint's range, extremes included, without bones
// running into each other.
#include "core/phantom/posture_sampler.h"

#include <gtest/gtest.h>

#include "core/geometry/rotation.h"
#include "core/util/thread_pool.h"

namespace handkin {
namespace {

const HandModel& Model() {
  static const HandModel model = [] {
    ThreadPool pool(2);
    HandModelOptions options;
    options.sdf_spacing_mm = 0.5;
    return std::move(*HandModel::Build(options, pool));
  }();
  return model;
}

TEST(PostureSampler, CoversEveryRangeOfMotionIncludingItsEnds) {
  PostureSamplerOptions options;
  options.count = 50;
  const auto postures = SamplePostures(Model(), options, 7);
  ASSERT_EQ(postures.size(), 51u);
  for (const auto& info : AllJoints()) {
    const JointTruth& t = Model().joint(info.joint);
    for (size_t k = 0; k < t.roles.size(); ++k) {
      double lo = 1e9, hi = -1e9;
      for (size_t p = 1; p < postures.size(); ++p) {
        const double v = postures[p].coordinates[Index(info.joint)][k];
        lo = std::min(lo, v);
        hi = std::max(hi, v);
        EXPECT_GE(v, t.range[k][0] - 1e-12);
        EXPECT_LE(v, t.range[k][1] + 1e-12);
      }
      // Relaxing a colliding posture may pull an extreme in a little, never far.
      const double span = t.range[k][1] - t.range[k][0];
      EXPECT_LT(lo - t.range[k][0], 0.2 * span) << info.name << " " << k;
      EXPECT_LT(t.range[k][1] - hi, 0.2 * span) << info.name << " " << k;
    }
  }
}

TEST(PostureSampler, BonesKeepTheirClearance) {
  PostureSamplerOptions options;
  options.count = 30;
  const auto postures = SamplePostures(Model(), options, 11);
  int relaxed = 0;
  for (const Posture& p : postures) {
    relaxed += p.relaxations > 0;
    if (p.relaxations < 40) {
      EXPECT_GE(MinimumClearance(Model(), p.poses), options.clearance_mm) << p.name;
    }
  }
  // The check is not idle: some sampled postures did need relaxing.
  EXPECT_GT(relaxed, 0);
}

TEST(PostureSampler, ReferenceFirstTheWholeHandMovesALittleAndSeedsRepeat) {
  PostureSamplerOptions options;
  options.count = 10;
  const auto a = SamplePostures(Model(), options, 3);
  const auto b = SamplePostures(Model(), options, 3);
  const auto c = SamplePostures(Model(), options, 4);
  EXPECT_EQ(a[0].name, "p00");
  EXPECT_EQ(a[10].name, "p10");
  for (const auto& pose : a[0].poses) EXPECT_LT(RotationAngle(pose.rotation), 1e-15);
  bool differs = false;
  for (size_t p = 1; p < a.size(); ++p) {
    const double deg = RadToDeg(RotationAngle(a[p].root.rotation));
    EXPECT_LE(deg, options.global_rotation_deg + 1e-9);
    EXPECT_EQ(a[p].coordinates, b[p].coordinates);
    differs |= a[p].coordinates != c[p].coordinates;
  }
  EXPECT_TRUE(differs);
}

}  // namespace
}  // namespace handkin
