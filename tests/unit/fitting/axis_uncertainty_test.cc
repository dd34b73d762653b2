// The bootstrap's summary (core/fitting/axis_uncertainty.h) on refits made by hand: what a
// 95 % cone and radius mean, and which refits count.
#include "core/fitting/axis_uncertainty.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "core/geometry/rotation.h"

namespace handkin {
namespace {

JointTypeFitResult TwoAxisFit() {
  JointTypeFitResult fit;
  fit.type = JointType::k2oia;
  fit.axes.type = JointType::k2oia;
  fit.axes.axes = {{Eigen::Vector3d::UnitX(), Eigen::Vector3d::Zero()},
                   {Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero()}};
  return fit;
}

JointObservations AtTheOrigin() {
  JointObservations obs;
  obs.parent_centroid = Eigen::Vector3d(0, 10, 0);
  obs.child_centroid = Eigen::Vector3d(0, -10, 0);  // the joint point: the origin
  return obs;
}

// 100 refits, the first axis tilted by k/10 degrees (k = 1..100) and moved k/100 mm.
std::vector<JointAxes> Tilted(bool swap_and_flip) {
  std::vector<JointAxes> out;
  for (int k = 1; k <= 100; ++k) {
    JointAxes a = TwoAxisFit().axes;
    a.axes[0].direction = Rot(Eigen::Vector3d::UnitY(), DegToRad(k / 10.0)) * a.axes[0].direction;
    a.axes[0].point = Eigen::Vector3d(0, 0, k / 100.0);
    if (swap_and_flip) {
      std::swap(a.axes[0], a.axes[1]);
      a.axes[1].direction *= -1;
    }
    out.push_back(a);
  }
  return out;
}

TEST(AxisUncertainty, IsThe95thPercentileOfTheRefitsAngleAndDistance) {
  const auto u = SummariseResamples(AtTheOrigin(), TwoAxisFit(), Tilted(false));
  ASSERT_EQ(u.size(), 2u);
  // The 95th or 96th of the 100 (how core/util/statistics.h's Percentile ranks).
  EXPECT_NEAR(u[0].direction_deg_95, 9.55, 0.051);
  // The line through (0, 0, z) tilted by t passes the origin at z cos t.
  EXPECT_NEAR(u[0].position_mm_95, 0.942, 0.006);
  EXPECT_NEAR(u[1].direction_deg_95, 0.0, 1e-9);
  EXPECT_EQ(u[0].resamples, 100);
  EXPECT_EQ(u[0].method, "bootstrap");
}

// A refit that returns its axes in the other order, or flipped, is the same fit.
TEST(AxisUncertainty, MatchesRefitsAxesByDirectionNotByOrderOrSign) {
  const auto plain = SummariseResamples(AtTheOrigin(), TwoAxisFit(), Tilted(false));
  const auto swapped = SummariseResamples(AtTheOrigin(), TwoAxisFit(), Tilted(true));
  EXPECT_NEAR(swapped[0].direction_deg_95, plain[0].direction_deg_95, 1e-9);
  EXPECT_NEAR(swapped[1].direction_deg_95, plain[1].direction_deg_95, 1e-9);
}

TEST(AxisUncertainty, NoRefitIsNoFigureNotZero) {
  const auto u = SummariseResamples(AtTheOrigin(), TwoAxisFit(), {});
  ASSERT_EQ(u.size(), 2u);
  EXPECT_TRUE(std::isnan(u[0].direction_deg_95));
  EXPECT_EQ(u[0].resamples, 0);
}

TEST(AxisUncertainty, ResamplesAreDrawnWithReplacementAndRepeatable) {
  const BootstrapOptions o;
  const auto a = ResampleRows(20, o, Joint::kMCP2, 7);
  EXPECT_EQ(a, ResampleRows(20, o, Joint::kMCP2, 7));
  EXPECT_NE(a, ResampleRows(20, o, Joint::kMCP2, 8));
  EXPECT_NE(a, ResampleRows(20, o, Joint::kMCP3, 7));
  ASSERT_EQ(a.size(), 20u);
  for (size_t i : a) EXPECT_LT(i, 20u);
  EXPECT_LT(std::set<size_t>(a.begin(), a.end()).size(), 20u) << "with replacement";
}

}  // namespace
}  // namespace handkin
