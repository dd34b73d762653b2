// Each of the eight joint types fitted to motions that type generates: exact ones are
// recovered to 1e-6, noisy ones within what the noise allows.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/fitting/joint_fit.h"
#include "core/fitting/type_selection.h"
#include "core/geometry/rotation.h"
#include "core/util/random.h"

namespace handkin {
namespace {

constexpr int kPostures = 40;

// A joint of `type` in a random frame: orthogonal types get orthogonal axes, oblique ones
// axes 37 degrees off orthogonal, non-intersecting ones axes a few millimetres apart.
JointAxes TrueAxes(JointType type, Rng& rng) {
  const JointTypeInfo& info = InfoOf(type);
  const Eigen::Matrix3d frame = RandomRotation(rng);
  const Eigen::Vector3d p0(rng.Uniform(-5, 5), rng.Uniform(-5, 5), rng.Uniform(-5, 5));
  JointAxes axes;
  axes.type = type;
  for (int k = 0; k < info.axes; ++k) {
    Eigen::Vector3d d = frame.col(k);
    if (!info.orthogonal && k > 0) d = (d + 0.75 * frame.col(0)).normalized();
    Eigen::Vector3d p = p0;
    if (!info.intersecting)
      p += 3.0 * k * frame.col((k + 1) % 3) + 2.0 * k * frame.col((k + 2) % 3);
    axes.axes.push_back({d, p});
  }
  if (info.coupled) axes.coupling = 0.4;
  return axes;
}

struct Synthetic {
  JointAxes truth;
  JointObservations obs;
  std::vector<RigidTransform> true_motions;
  double rms_angle = 0;  // of the first coordinate, radians
};

// Motions of `truth` for random coordinates (the first spans +-60 degrees, the others less),
// measured with isotropic noise of RMS angle noise_r (rad) and RMS length noise_t (mm).
Synthetic Generate(JointType type, double noise_r, double noise_t, uint64_t seed) {
  Rng rng(seed);
  Synthetic s;
  s.truth = TrueAxes(type, rng);
  s.obs.joint = Joint::kMCP3;
  s.obs.parent_centroid = Eigen::Vector3d(0, 30, 0);
  s.obs.child_centroid = Eigen::Vector3d(1, -20, 2);
  const auto noise = [&rng](double sigma) -> Eigen::Vector3d {
    const double c = sigma / std::sqrt(3.0);
    const double x = rng.Normal() * c, y = rng.Normal() * c, z = rng.Normal() * c;
    return {x, y, z};
  };
  double sum_q2 = 0;
  for (int j = 0; j < kPostures; ++j) {
    std::vector<double> q;
    for (int k = 0; k < InfoOf(type).dof; ++k) q.push_back(rng.Uniform(-1.05, 1.05) / (1 + k));
    sum_q2 += q[0] * q[0];
    const RigidTransform m = s.truth.Motion(q);
    s.true_motions.push_back(m);
    JointObservation row;
    row.posture = "p" + std::to_string(j);
    row.rotation = MatrixFromRotationVector(noise(noise_r)) * m.rotation;
    row.displacement = m.CentroidDisplacement(s.obs.child_centroid) + noise(noise_t);
    // Weights as eqs. 12 and 16 give them: 1 / sigma^2 of the whole error.
    row.w_r = noise_r > 0 ? 1.0 / (noise_r * noise_r) : 1e6;
    row.w_t = noise_t > 0 ? 1.0 / (noise_t * noise_t) : 1e6 / 3283.0;
    s.obs.rows.push_back(row);
  }
  s.rms_angle = std::sqrt(sum_q2 / kPostures);
  return s;
}

class EveryJointType : public ::testing::TestWithParam<JointType> {};

// 1e-6 in radians (rotations, axis directions) and millimetres (translations, axis lines).
TEST_P(EveryJointType, RecoversExactMotionsToOneMillionth) {
  const JointType type = GetParam();
  const Synthetic s = Generate(type, 0, 0, 100 + static_cast<int>(type));
  JointFitOptions options;
  options.loocv = false;
  const JointTypeFitResult fit = FitJointType(s.obs, type, options);

  EXPECT_LT(DegToRad(fit.discrepancy.rot_max_deg), 1e-6);
  EXPECT_LT(fit.discrepancy.trans_max_mm, 1e-6);
  for (int j = 0; j < kPostures; ++j) {
    const RigidTransform m = fit.axes.Motion(fit.angles[j]);
    EXPECT_LT(AngDist(m.rotation, s.true_motions[j].rotation), 1e-6);
    EXPECT_LT((m.translation - s.true_motions[j].translation).norm(), 1e-6);
  }
  // Three orthogonal intersecting axes turn a bone into any orientation: their directions are
  // not determined by the motion (any frame reproduces it), so only the motion is checked.
  if (type == JointType::k3oia) return;
  const Eigen::Vector3d at = JointReferencePoint(s.obs);
  for (size_t k = 0; k < s.truth.axes.size(); ++k) {
    EXPECT_LT(AxisAngle(fit.axes.axes[k].direction, s.truth.axes[k].direction), 1e-6) << k;
    EXPECT_LT(AxisOffsetNear(fit.axes.axes[k], s.truth.axes[k], at), 1e-6) << k;
  }
  if (InfoOf(type).coupled) {
    EXPECT_NEAR(std::abs(fit.axes.coupling), 0.4, 1e-6);
  }
}

TEST_P(EveryJointType, FitsNoisyMotionsWithinTheNoise) {
  const JointType type = GetParam();
  const double noise_r = DegToRad(1.0), noise_t = 0.1;
  const Synthetic s = Generate(type, noise_r, noise_t, 200 + static_cast<int>(type));
  const JointTypeFitResult fit = FitJointType(s.obs, type, JointFitOptions{});
  const int dof = InfoOf(type).dof;

  // A correct model leaves the noise as its residual: no more than its RMS, and (with fewer
  // coordinates than rotational freedoms) not much less.
  EXPECT_LE(fit.discrepancy.rot_mean_deg, RadToDeg(noise_r));
  if (dof < 3) {
    EXPECT_GE(fit.discrepancy.rot_mean_deg, 0.3 * RadToDeg(noise_r));
  }
  // The modelled displacement inherits the modelled rotation's error over the lever from the
  // axis to the centroid (about 25 mm here).
  EXPECT_LE(fit.discrepancy.trans_mean_mm, noise_t + noise_r * 25.0);

  // The model filters the rotational noise: its rotations lie closer to the true ones than
  // the measurements do (where it cannot follow every rotation).
  double model_r = 0, meas_r = 0;
  for (int j = 0; j < kPostures; ++j) {
    const RigidTransform m = fit.axes.Motion(fit.angles[j]);
    const RigidTransform& t = s.true_motions[j];
    model_r += AngDist(m.rotation, t.rotation);
    meas_r += AngDist(s.obs.rows[j].rotation, t.rotation);
  }
  if (dof < 3) {
    EXPECT_LT(model_r, meas_r);
  }

  // Where an axis is fixed by the rotations to first order (hinges, and the orthogonal
  // two-axis types), its direction is within a few standard errors:
  // sigma per component / (sqrt(n) * RMS angle).
  if (type == JointType::k1a || type == JointType::k2oia || type == JointType::k2ona) {
    const double standard_error =
        RadToDeg(noise_r / std::sqrt(3.0) / (std::sqrt(kPostures) * s.rms_angle));
    EXPECT_LT(RadToDeg(AxisAngle(fit.axes.axes[0].direction, s.truth.axes[0].direction)),
              5 * standard_error);
  }
  // Leaving a posture out can only make it harder to explain.
  ASSERT_TRUE(fit.loocv.has_value());
  EXPECT_GE(fit.loocv->rot_mean_deg, fit.discrepancy.rot_mean_deg - 1e-9);
  EXPECT_GE(fit.loocv->trans_mean_mm, fit.discrepancy.trans_mean_mm - 1e-9);
}

// The joint's outlier test on motions of this type: with noise only, whichever type explains
// them best, no posture stands out; exact motions leave nothing out either.
TEST_P(EveryJointType, NoiseIsNoReasonToLeaveAPostureOut) {
  const JointType type = GetParam();
  JointFitOptions options;
  options.loocv = false;
  for (const double noise_deg : {0.0, 1.5}) {
    const Synthetic s =
        Generate(type, DegToRad(noise_deg), noise_deg > 0 ? 0.15 : 0, 300 + static_cast<int>(type));
    for (const JointTypeFitResult& c : FitEveryType(s.obs, options)) {
      EXPECT_TRUE(c.left_out.empty())
          << NameOf(c.type) << " at " << noise_deg << " deg: " << c.left_out.size() << " left out"
          << (c.left_out.empty() ? "" : " " + c.left_out[0].reason);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllTypes, EveryJointType,
                         ::testing::Values(JointType::k1a, JointType::k2cia, JointType::k2oia,
                                           JointType::k2ia, JointType::k2ona, JointType::k2na,
                                           JointType::k3oia, JointType::k3ona),
                         [](const auto& p) { return "t" + std::string(NameOf(p.param)); });

TEST(AxisPositions, PinTheUnseenComponentToThePointNearestTheJoint) {
  const Synthetic s = Generate(JointType::k1a, 0, 0, 7);
  JointFitOptions options;
  options.loocv = false;
  const JointTypeFitResult fit = FitJointType(s.obs, JointType::k1a, options);
  const JointAxis& a = fit.axes.axes[0];
  // The point is the foot of the perpendicular from the joint's reference point.
  EXPECT_LT(std::abs(a.direction.dot(a.point - JointReferencePoint(s.obs))), 1e-6);
}

// The corrected least squares of eq. 13 needs the angles' covariance: where two axes are one
// (their angles cannot be told apart) or a row's weight is infinite, it leaves the row
// uncorrected rather than turning the points into NaN.
TEST(AxisPositions, StayFiniteWhereTheAnglesCannotBeToldApart) {
  Synthetic s = Generate(JointType::k2ia, DegToRad(1.0), 0.1, 9);
  const Eigen::Vector3d a = s.truth.axes[0].direction;
  std::vector<std::vector<double>> angles;
  for (size_t j = 0; j < s.obs.rows.size(); ++j) angles.push_back({0.3, 0.1 * (j % 5)});
  for (const auto& points : {FitAxisPositions(s.obs, JointType::k2ia, {a, a}, 0, angles, -1),
                             FitAxisPositions(s.obs, JointType::k2na, {a, a}, 0, angles, -1)})
    for (const Eigen::Vector3d& p : points) EXPECT_TRUE(p.allFinite()) << p.transpose();
  s.obs.rows[3].w_r = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& p :
       FitAxisPositions(s.obs, JointType::k2ia, {a, s.truth.axes[1].direction}, 0, angles, -1))
    EXPECT_TRUE(p.allFinite()) << p.transpose();
  AxisPositionOptions o;
  std::string why;
  o.max_correction = 1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("max_correction"), std::string::npos);
}

// Rows `bad` of `obs` turned 30 degrees further about a random axis: registration's gross errors.
void Corrupt(JointObservations& obs, const std::vector<int>& bad, uint64_t seed) {
  Rng rng(seed);
  for (int j : bad) {
    const Eigen::Vector3d axis =
        Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
    obs.rows[static_cast<size_t>(j)].rotation =
        Rot(axis, DegToRad(30)) * obs.rows[static_cast<size_t>(j)].rotation;
  }
}

TEST(OutlierTest, AHingeLeavesOutThePosesThatAreOffAndKeepsItsAxis) {
  Synthetic s = Generate(JointType::k1a, DegToRad(1.0), 0.1, 31);
  Corrupt(s.obs, {3, 17, 29}, 5);
  const std::vector<JointTypeFitResult> all = FitEveryType(s.obs, JointFitOptions{});
  const JointTypeFitResult& fit = all[static_cast<int>(JointType::k1a)];
  ASSERT_EQ(fit.left_out.size(), 3u);
  EXPECT_EQ(fit.left_out[0].posture, "p3");
  EXPECT_EQ(fit.left_out[1].posture, "p17");
  EXPECT_EQ(fit.left_out[2].posture, "p29");
  for (const LeftOutPosture& p : fit.left_out) {
    EXPECT_GT(p.rot_deg, 15) << p.posture;  // the hinge's own residual
    EXPECT_NE(p.reason.find("median"), std::string::npos) << p.reason;
  }
  // Every type is compared on the same postures.
  for (const JointTypeFitResult& c : all) EXPECT_EQ(c.left_out.size(), 3u) << NameOf(c.type);
  EXPECT_FALSE(fit.inlier[3]);
  EXPECT_TRUE(fit.inlier[4]);
  // The discrepancies and the cross-validation are the clean postures': the noise's.
  EXPECT_LE(fit.discrepancy.rot_mean_deg, 1.0);
  ASSERT_TRUE(fit.loocv.has_value());
  EXPECT_LE(fit.loocv->rot_mean_deg, 1.2);
  EXPECT_LT(RadToDeg(AxisAngle(fit.axes.axes[0].direction, s.truth.axes[0].direction)), 0.5);

  // Counted, the same three poses pull the axis and fill the discrepancy.
  JointFitOptions keep;
  keep.outliers.enabled = false;
  const JointTypeFitResult plain = FitEveryType(s.obs, keep)[static_cast<int>(JointType::k1a)];
  EXPECT_TRUE(plain.left_out.empty());
  EXPECT_GT(plain.discrepancy.rot_mean_deg, 2 * fit.discrepancy.rot_mean_deg);
}

TEST(OutlierTest, LeavesOutAtMostATenthOfThePostures) {
  Synthetic s = Generate(JointType::k1a, DegToRad(1.0), 0.1, 32);
  Corrupt(s.obs, {1, 5, 9, 13, 17, 21, 25, 29}, 6);  // 8 of 40
  JointFitOptions options;
  options.loocv = false;
  EXPECT_EQ(FitEveryType(s.obs, options)[0].left_out.size(), 4u);
  // Fewer than ten postures: a tenth is none.
  JointObservations few = SelectRows(s.obs, {0, 1, 2, 3, 4, 6, 7, 8, 10});
  EXPECT_TRUE(FitEveryType(few, options)[0].left_out.empty());
}

TEST(OutlierTest, OptionsOutsideTheirRangesAreRefused) {
  std::string why;
  EXPECT_TRUE(OutlierOptions{}.IsValid(&why));
  EXPECT_FALSE((OutlierOptions{.factor = 0.5}).IsValid(&why));
  EXPECT_FALSE((OutlierOptions{.max_fraction = 0.7}).IsValid(&why));
  EXPECT_NE(why.find("max_fraction"), std::string::npos);
}

TEST(TypeSelection, CountsEachTypesStructuralParameters) {
  EXPECT_EQ(StructuralParameters(JointType::k1a), 4);    // a direction, a point across it
  EXPECT_EQ(StructuralParameters(JointType::k2cia), 7);  // + an orthogonal axis, a point, c
  EXPECT_EQ(StructuralParameters(JointType::k2oia), 6);
  EXPECT_EQ(StructuralParameters(JointType::k2na), 8);
  EXPECT_EQ(StructuralParameters(JointType::k3oia), 6);  // a frame and a point
  EXPECT_EQ(StructuralParameters(JointType::k3ona), 9);
  EXPECT_TRUE(Simpler(JointType::k2cia, JointType::k2oia));  // one coordinate
  EXPECT_TRUE(Simpler(JointType::k2oia, JointType::k2na));
  EXPECT_EQ(SelectionFromName("bic"), Selection::kBic);
  EXPECT_FALSE(SelectionFromName("aic").has_value());
}

// BIC finds the type that generated the motions, and tells it from every simpler type.
TEST(TypeSelection, BicChoosesTheGeneratingType) {
  for (const JointType truth : {JointType::k1a, JointType::k2oia, JointType::k2na}) {
    const Synthetic s = Generate(truth, DegToRad(1.0), 0.1, 400 + static_cast<int>(truth));
    const std::vector<JointTypeFitResult> all = FitEveryType(s.obs, JointFitOptions{});
    EXPECT_EQ(ChooseType(all, Selection::kBic, {3, 2}).type, truth) << NameOf(truth);
    for (JointType t : IndistinguishableSimplerTypes(all, truth))
      ADD_FAILURE() << NameOf(truth) << " not told from " << NameOf(t);
    // A richer type pays for coordinates that follow only the noise: the data prefers the
    // truth strongly (more than 6 below), so it is not merely "not told apart".
    EXPECT_LT(Bic(all[static_cast<size_t>(truth)]) + 6,
              Bic(all[static_cast<size_t>(JointType::k3ona)]))
        << NameOf(truth);
  }
}

// Registration's sigmas are its repeatability and may understate its error several times:
// BIC then scales the residuals by what the best type shows (NoiseScale) and still finds the
// type that generated the motions, where taking the sigmas as they are would not.
TEST(TypeSelection, BicFindsTheGeneratingTypeWhenTheSigmasUnderstateTheError) {
  int fooled = 0;
  for (const JointType truth : {JointType::k1a, JointType::k2oia, JointType::k2na}) {
    Synthetic s = Generate(truth, DegToRad(1.0), 0.1, 500 + static_cast<int>(truth));
    for (JointObservation& row : s.obs.rows) {
      row.w_r *= 9;  // sigmas a third of the error
      row.w_t *= 9;
    }
    const std::vector<JointTypeFitResult> all = FitEveryType(s.obs, JointFitOptions{});
    const double scale = NoiseScale(all);
    // Not 9: these motions have no parent whose rotational error the displacements inherit,
    // which Score() allows for, so with true sigmas the reduced chi^2 is below 1.
    EXPECT_GT(scale, 2) << NameOf(truth);
    EXPECT_EQ(ChooseType(all, Selection::kBic, {3, 2}).type, truth) << NameOf(truth);
    const auto as_given = std::min_element(
        all.begin(), all.end(), [](const auto& a, const auto& b) { return Bic(a) < Bic(b); });
    std::printf("%s: noise scale %.2f; with the sigmas as given BIC picks %s\n",
                std::string(NameOf(truth)).c_str(), scale,
                std::string(NameOf(as_given->type)).c_str());
    fooled += as_given->type != truth;
  }
  EXPECT_GE(fooled, 1) << "the case is one that needs the scale";
}

// The loocv rule is the limits rule on the cross-validated discrepancies.
TEST(TypeSelection, LoocvAppliesTheLimitsToTheCrossValidatedDiscrepancies) {
  const Synthetic s = Generate(JointType::k2oia, DegToRad(1.0), 0.1, 41);
  const std::vector<JointTypeFitResult> all = FitEveryType(s.obs, JointFitOptions{});
  for (const ModelLimits limits : {ModelLimits{1.0, 0.5}, ModelLimits{3, 2}, ModelLimits{40, 40}}) {
    const JointType chosen = ChooseType(all, Selection::kLoocv, limits).type;
    for (const JointTypeFitResult& c : all) {
      const bool meets =
          c.loocv->rot_mean_deg <= limits.rot_deg && c.loocv->trans_mean_mm <= limits.trans_mm;
      if (c.type == chosen) break;
      EXPECT_FALSE(meets) << NameOf(c.type) << " comes first and meets the limits";
    }
  }
  // Without cross-validation: the full-data discrepancies, as the limits rule.
  JointFitOptions no_cv;
  no_cv.loocv = false;
  const std::vector<JointTypeFitResult> plain = FitEveryType(s.obs, no_cv);
  EXPECT_EQ(ChooseType(plain, Selection::kLoocv, {3, 2}).type,
            ChooseType(plain, Selection::kLimits, {3, 2}).type);
}

// Eq. 11 does not see where axes lie: the types that differ only in that share one solution.
TEST(JointFit, TypesThatModelRotationsAlikeShareOneRotationFit) {
  std::vector<std::vector<std::string_view>> names;
  for (const auto& group : RotationModelGroups()) {
    names.emplace_back();
    for (JointType t : group) names.back().push_back(NameOf(t));
  }
  const std::vector<std::vector<std::string_view>> expected = {
      {"1a"}, {"2cia"}, {"2oia", "2ona"}, {"2ia", "2na"}, {"3oia"}, {"3ona"}};
  EXPECT_EQ(names, expected);
  // Fitted together or alone, to the bit.
  const Synthetic s = Generate(JointType::k2na, DegToRad(1.0), 0.1, 51);
  JointFitOptions o;
  o.loocv = false;
  for (const auto& group : RotationModelGroups()) {
    const std::vector<JointTypeFitResult> together = FitJointTypes(s.obs, group, o);
    ASSERT_EQ(together.size(), group.size());
    for (size_t k = 0; k < group.size(); ++k) {
      const JointTypeFitResult alone = FitJointType(s.obs, group[k], o);
      EXPECT_EQ(together[k].type, group[k]);
      EXPECT_EQ(together[k].cost, alone.cost) << NameOf(group[k]);
      EXPECT_EQ(together[k].angles, alone.angles) << NameOf(group[k]);
      for (size_t a = 0; a < alone.axes.axes.size(); ++a) {
        EXPECT_EQ(together[k].axes.axes[a].direction, alone.axes.axes[a].direction);
        EXPECT_EQ(together[k].axes.axes[a].point, alone.axes.axes[a].point);
      }
    }
  }
}

TEST(JointFit, LeavesNothingToFitWithoutObservations) {
  JointObservations empty;
  const JointTypeFitResult fit = FitJointType(empty, JointType::k2oia, JointFitOptions{});
  EXPECT_TRUE(fit.angles.empty());
  EXPECT_FALSE(fit.loocv.has_value());
}

}  // namespace
}  // namespace handkin
