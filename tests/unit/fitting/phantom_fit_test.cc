// The whole hand fitted to the phantom's true poses, with the error a registration leaves
// (about 1.5 degrees and 0.15 mm per pose) and without: axes against the truth and against
// the closed-form SARA / SCoRE estimates, type selection, LOOCV, roles and signs, finger
// chains and forward kinematics.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "core/fitting/chain_fit.h"
#include "core/fitting/closed_form.h"
#include "core/fitting/hand_fit.h"
#include "core/geometry/rotation.h"
#include "core/phantom/phantom.h"
#include "core/phantom/truth_poses.h"
#include "core/util/thread_pool.h"

namespace handkin {
namespace {

// The range a coordinate covers over the phantom's postures (the reference's 0 included).
std::array<double, 2> CoveredRangeDeg(const PhantomTruth& truth, Joint joint, size_t coordinate) {
  std::array<double, 2> r = {0, 0};
  for (const TruthPosture& p : truth.postures) {
    r[0] = std::min(r[0], RadToDeg(p.coordinates[Index(joint)][coordinate]));
    r[1] = std::max(r[1], RadToDeg(p.coordinates[Index(joint)][coordinate]));
  }
  return r;
}

constexpr double kNoiseDeg = 1.5, kNoiseMm = 0.15;

// Limits just above what the noise leaves (a hinge explains its poses to about 1.6 degrees
// and 0.5 mm): every simplification the truth does not allow shows. At the paper's presets the
// phantom's thumb is simplified - its MCP1 abducts only 25 degrees and its CMC1 axes, 9 mm
// apart, are explained by intersecting ones to about 2 mm.
constexpr ModelLimits kNearNoise{3.0, 1.5};

struct Fixture {
  PhantomTruth truth;
  PoseSet noisy, exact;
  HandFit noisy_fit, exact_fit;  // at kNearNoise
  std::vector<FingerChainFit> exact_chains, noisy_chains;
};

const Fixture& F() {
  static const std::unique_ptr<Fixture> f = [] {
    auto fx = std::make_unique<Fixture>();
    ThreadPool pool;
    Progress& progress = NoProgress();
    PhantomOptions options;
    options.model.sdf_spacing_mm = 1.0;  // the poses do not depend on it
    fx->truth = SimulateTruth(options, pool).value();
    fx->noisy = NoisyTruthPoses(fx->truth, DegToRad(kNoiseDeg), kNoiseMm, 11);
    fx->exact = TruthPoses(fx->truth);
    HandFitOptions o;
    o.limits = kNearNoise;
    o.cross_validate_every_type = true;
    fx->noisy_fit = FitHand(fx->noisy, o, pool, progress).value();
    o.joint.loocv = false;
    fx->exact_fit = FitHand(fx->exact, o, pool, progress).value();
    fx->exact_chains = FitFingerChains(fx->exact_fit, fx->exact, {}, pool);
    fx->noisy_chains = FitFingerChains(fx->noisy_fit, fx->noisy, {}, pool);
    return fx;
  }();
  return *f;
}

// The fit of the true type: the model's own (refined) where it selected that type.
const JointTypeFitResult& TrueTypeFit(const HandFit& fit, const JointTruth& t) {
  const JointModel& m = fit.joints[Index(t.joint)];
  return m.type == t.axes.type ? m.selected() : m.candidates[static_cast<int>(t.axes.type)];
}

TEST(PhantomFit, SelectsThePhantomsTrueStructureAtLimitsNearTheNoise) {
  int true_dof = 0;
  for (const JointTruth& t : F().truth.joints) {
    const JointModel& m = F().noisy_fit.joints[Index(t.joint)];
    EXPECT_EQ(m.type, t.axes.type) << NameOf(t.joint);
    EXPECT_TRUE(m.meets_limits) << NameOf(t.joint);
    true_dof += InfoOf(t.axes.type).dof;
  }
  EXPECT_EQ(F().noisy_fit.dof, true_dof);
}

// BIC needs no limits, and cross-validation takes the intermediate preset's: on the phantom's
// 50 noisy postures they find the hand's structure.
TEST(PhantomFit, SelectionByLoocvOrBicFindsThePhantomsStructure) {
  for (const Selection rule : {Selection::kLoocv, Selection::kBic}) {
    HandFit fit = F().noisy_fit;
    SelectTypes(fit, HandFitOptions::Preset("intermediate")->limits, {}, rule);
    int true_types = 0;
    std::string wrong;
    for (const JointTruth& t : F().truth.joints) {
      const JointType got = fit.joints[Index(t.joint)].type;
      if (got == t.axes.type) {
        ++true_types;
      } else {
        wrong += fmt::format(" {} {} (true {})", NameOf(t.joint), NameOf(got), NameOf(t.axes.type));
      }
    }
    std::printf("selection %s: %d of 18 true types, %d DoF;%s\n", std::string(NameOf(rule)).c_str(),
                true_types, fit.dof, wrong.c_str());
    EXPECT_GE(true_types, 16) << NameOf(rule) << wrong;
    EXPECT_EQ(fit.selection, rule);
  }
}

TEST(PhantomFit, SimplerPresetsGiveFewerDegreesOfFreedom) {
  HandFit fit = F().noisy_fit;
  EXPECT_EQ(fit.joints[Index(Joint::kCMC1)].type, JointType::k2ona);
  SelectTypes(fit, HandFitOptions::Preset("complex")->limits);
  const int complex_dof = fit.dof;
  EXPECT_LE(complex_dof, F().noisy_fit.dof);
  SelectTypes(fit, HandFitOptions::Preset("intermediate")->limits);
  const int intermediate_dof = fit.dof;
  SelectTypes(fit, HandFitOptions::Preset("simple")->limits);
  EXPECT_LE(fit.dof, intermediate_dof);
  EXPECT_LT(intermediate_dof, complex_dof);
  EXPECT_GE(fit.dof, 18);  // every fitted joint keeps at least one coordinate
  // The selected type is always the simplest that meets the limits.
  for (const JointModel& m : fit.joints) {
    for (int t = 0; t < static_cast<int>(m.type); ++t) {
      const Discrepancy& d = m.candidates[t].discrepancy;
      EXPECT_FALSE(d.rot_mean_deg <= 9 && d.trans_mean_mm <= 6) << NameOf(m.joint);
    }
  }
}

TEST(PhantomFit, PinnedTypesAreKept) {
  HandFit fit = F().noisy_fit;
  std::array<std::optional<JointType>, kJointCount> pins;
  pins[Index(Joint::kPIP3)] = JointType::k3ona;
  SelectTypes(fit, fit.limits, pins);
  EXPECT_EQ(fit.joints[Index(Joint::kPIP3)].type, JointType::k3ona);
  EXPECT_TRUE(fit.joints[Index(Joint::kPIP3)].pinned);
  EXPECT_EQ(fit.dof, F().noisy_fit.dof + 2);
}

// SARA's direction is eq. 11's; the model refines it on the translations too (joint_refinement.h),
// which on average brings hinges closer to the truth but, in one draw of the noise, may leave a
// hinge a little further than SARA's.
TEST(PhantomFit, HingeAxesAreAtLeastAsCloseAsSaraOnAverage) {
  double fitted_deg = 0, sara_deg = 0, fitted_mm = 0, sara_mm = 0;
  for (const JointTruth& t : F().truth.joints) {
    if (t.axes.type != JointType::k1a) continue;
    const JointObservations obs = ObserveJoint(F().noisy, t.joint);
    const Eigen::Vector3d at = JointReferencePoint(obs);
    const JointAxis& fitted = TrueTypeFit(F().noisy_fit, t).axes.axes[0];
    const JointAxis sara = SaraAxis(obs);
    const JointAxis& truth = t.axes.axes[0];
    const double deg = RadToDeg(AxisAngle(fitted.direction, truth.direction));
    const double sara_angle = RadToDeg(AxisAngle(sara.direction, truth.direction));
    EXPECT_LE(deg, sara_angle + 0.1) << NameOf(t.joint);
    fitted_deg += deg;
    sara_deg += sara_angle;
    fitted_mm += AxisOffsetNear(fitted, truth, at);
    sara_mm += AxisOffsetNear(sara, truth, at);
  }
  EXPECT_LE(fitted_deg, sara_deg);
  EXPECT_LE(fitted_mm, sara_mm);
}

// The model is each joint's selected type refined on rotations and translations together; the
// candidates stay the paper's two-stage fits. The refinement takes each posture's angle from
// its translation too, so the angles come closer to the truth (and the rotation residuals grow).
TEST(PhantomFit, TheSelectedTypeIsRefinedAndItsAnglesComeCloserToTheTruth) {
  double refined = 0, two_stage = 0;
  int n = 0;
  for (const JointTruth& t : F().truth.joints) {
    const JointModel& m = F().noisy_fit.joints[Index(t.joint)];
    ASSERT_TRUE(m.refined.has_value()) << NameOf(t.joint);
    EXPECT_EQ(&m.selected(), &*m.refined);
    // The refinement moved the axes. (Not necessarily to smaller plain translation residuals:
    // part of each is the proximal bone's rotational error, which the whitening leaves be.)
    const JointTypeFitResult& candidate = m.candidates[static_cast<int>(m.type)];
    EXPECT_GT(AxisAngle(m.refined->axes.axes[0].direction, candidate.axes.axes[0].direction), 0)
        << NameOf(t.joint);
    if (t.axes.type != JointType::k1a || m.type != JointType::k1a) continue;
    const JointTypeFitResult& paper = m.candidates[static_cast<int>(m.type)];
    for (size_t j = 0; j < paper.postures.size(); ++j) {
      const auto p =
          std::find_if(F().truth.postures.begin(), F().truth.postures.end(),
                       [&](const TruthPosture& tp) { return tp.name == paper.postures[j]; });
      ASSERT_NE(p, F().truth.postures.end());
      const double q = p->coordinates[Index(t.joint)][0];
      refined += std::abs(m.refined->angles[j][0] - q);
      two_stage += std::abs(paper.angles[j][0] - q);
      ++n;
    }
  }
  ASSERT_GT(n, 0);
  EXPECT_LT(refined, 0.9 * two_stage);
}

TEST(PhantomFit, TheTwoStageFitAloneIsTheMocapPresetsAndAnOption) {
  EXPECT_FALSE(HandFitOptions::Preset("mocap")->refine_selected);
  ThreadPool pool;
  HandFitOptions o;
  o.limits = kNearNoise;
  o.joint.loocv = false;
  o.bootstrap.resamples = 0;
  o.refine_selected = false;
  const HandFit fit = FitHand(F().noisy, o, pool, NoProgress()).value();
  for (const JointModel& m : fit.joints) {
    EXPECT_FALSE(m.refined.has_value()) << NameOf(m.joint);
    EXPECT_EQ(&m.selected(), &m.candidates[static_cast<int>(m.type)]);
  }
}

TEST(PhantomFit, TwoAxisJointsBeatSaraAndMatchScore) {
  double fitted_sum = 0, sara_sum = 0;
  int n = 0;
  for (const JointTruth& t : F().truth.joints) {
    if (InfoOf(t.axes.type).axes != 2) continue;
    const JointObservations obs = ObserveJoint(F().noisy, t.joint);
    const JointAxes& fitted = TrueTypeFit(F().noisy_fit, t).axes;
    fitted_sum += RadToDeg(AxisAngle(fitted.axes[0].direction, t.axes.axes[0].direction));
    sara_sum += RadToDeg(AxisAngle(SaraAxis(obs).direction, t.axes.axes[0].direction));
    ++n;
    if (!InfoOf(t.axes.type).intersecting) continue;
    // The centre of an intersecting joint: eq. 13 and SCoRE solve the same least-squares
    // problem, with modelled and with measured rotations.
    EXPECT_LE((fitted.axes[0].point - t.axes.axes[0].point).norm(),
              (ScoreCentre(obs) - t.axes.axes[0].point).norm() + 0.05)
        << NameOf(t.joint);
  }
  ASSERT_EQ(n, 6);  // MCP1-5, CMC1
  // SARA's single axis mixes the two motions; the fitted first axis is far closer on average.
  EXPECT_LT(fitted_sum / n, 0.5 * sara_sum / n);
}

TEST(PhantomFit, AxesOfJointsWithLargeRangesAreAccurate) {
  for (const JointTruth& t : F().truth.joints) {
    const JointTypeFitResult& fit = TrueTypeFit(F().noisy_fit, t);
    const Eigen::Vector3d at = JointReferencePoint(ObserveJoint(F().noisy, t.joint));
    for (size_t k = 0; k < t.axes.axes.size(); ++k) {
      const std::array<double, 2> covered =
          CoveredRangeDeg(F().truth, t.joint, std::min(k, t.range.size() - 1));
      const double range = covered[1] - covered[0];
      const double angle =
          RadToDeg(AxisAngle(fit.axes.axes[k].direction, t.axes.axes[k].direction));
      const double offset = AxisOffsetNear(fit.axes.axes[k], t.axes.axes[k], at);
      if (t.axes.type == JointType::k1a && range > 60) {
        EXPECT_LT(angle, 0.5) << NameOf(t.joint);
        EXPECT_LT(offset, 0.2) << NameOf(t.joint);
      } else if (t.axes.type == JointType::k2oia && range > 60) {
        // A two-axis frame's turn about its common normal is seen by the rotations only to
        // second order (flexion and abduction together), so it is known to degrees, not
        // tenths (MCP1, whose abduction spans 25 degrees: 5.5 degrees mean over 12 noise
        // seeds, fitting_bench --coverage 12); the axis's place is still fixed by the
        // translations.
        EXPECT_LT(angle, 6.5) << NameOf(t.joint);
        EXPECT_LT(offset, 0.2) << NameOf(t.joint);
      }
    }
  }
}

// Every joint of `fit` has the truth's coordinates: the same roles, axes that point the true
// ones' way (flexion positive), and the ranges the postures cover within `range_tolerance_deg`.
void ExpectTheTruthsCoordinates(const PhantomTruth& truth, const HandFit& fit,
                                double range_tolerance_deg) {
  for (const JointTruth& t : truth.joints) {
    const JointModel& m = fit.joints[Index(t.joint)];
    const std::vector<Coordinate> coordinates = m.Coordinates();
    ASSERT_EQ(coordinates.size(), t.roles.size()) << NameOf(t.joint);
    for (size_t k = 0; k < coordinates.size(); ++k) {
      EXPECT_EQ(coordinates[k].role, t.roles[k]) << NameOf(t.joint) << " " << k;
      EXPECT_GT(m.selected().axes.axes[k].direction.dot(t.axes.axes[k].direction), 0.9)
          << NameOf(t.joint) << " " << k;
      const std::array<double, 2> covered = CoveredRangeDeg(truth, t.joint, k);
      EXPECT_NEAR(coordinates[k].range_deg[0], covered[0], range_tolerance_deg) << NameOf(t.joint);
      EXPECT_NEAR(coordinates[k].range_deg[1], covered[1], range_tolerance_deg) << NameOf(t.joint);
    }
  }
}

// Ranges of motion are those the postures cover: exactly from exact poses, and within about
// twice the relative motions' noise (2.1 degrees RMS) from noisy ones.
TEST(PhantomFit, RolesAndSignsMatchTheTruth) {
  ExpectTheTruthsCoordinates(F().truth, F().noisy_fit, 5.0);
  ExpectTheTruthsCoordinates(F().truth, F().exact_fit, 1e-3);
}

TEST(PhantomFit, LeaveOneOutIsNeverBelowTheFullDataErrorOnAverage) {
  for (const JointModel& m : F().noisy_fit.joints) {
    double full = 0, loocv = 0;
    for (const JointTypeFitResult& c : m.candidates) {
      ASSERT_TRUE(c.loocv.has_value());
      full += c.discrepancy.rot_mean_deg + c.discrepancy.trans_mean_mm;
      loocv += c.loocv->rot_mean_deg + c.loocv->trans_mean_mm;
    }
    EXPECT_GE(loocv, full) << NameOf(m.joint);
    const JointTypeFitResult& chosen = m.candidates[static_cast<int>(m.type)];
    EXPECT_GE(chosen.loocv->rot_mean_deg, chosen.discrepancy.rot_mean_deg) << NameOf(m.joint);
  }
}

// By default only the types the rule may choose are cross-validated: each type up to the
// first that meets the limits, and the selected one; their figures are those of a fit that
// cross-validates every type.
TEST(PhantomFit, CrossValidatesTheTypesUpToTheFirstThatMeetsTheLimits) {
  ThreadPool pool;
  HandFitOptions o;
  o.limits = kNearNoise;
  const HandFit fit = FitHand(F().noisy, o, pool, NoProgress()).value();
  int skipped = 0;
  for (const JointModel& m : fit.joints) {
    const JointModel& every = F().noisy_fit.joints[Index(m.joint)];
    ASSERT_EQ(m.type, every.type) << NameOf(m.joint);
    bool met = false;
    for (const JointTypeFitResult& c : m.candidates) {
      const JointTypeFitResult& e = every.candidates[static_cast<size_t>(c.type)];
      const bool expected = !met || c.type == m.type;
      met = met || MeetsLimits(c.discrepancy, o.limits);
      ASSERT_EQ(c.loocv.has_value(), expected) << NameOf(m.joint) << " " << NameOf(c.type);
      skipped += !expected;
      if (!c.loocv) continue;
      EXPECT_EQ(c.loocv->rot_mean_deg, e.loocv->rot_mean_deg);
      EXPECT_EQ(c.loocv->trans_max_mm, e.loocv->trans_max_mm);
    }
  }
  EXPECT_GT(skipped, 18 * 4) << "most of the work is the types after the chosen one";
}

TEST(PhantomFit, ExactPosesAreExplainedExactly) {
  for (const JointTruth& t : F().truth.joints) {
    const JointModel& m = F().exact_fit.joints[Index(t.joint)];
    EXPECT_EQ(m.type, t.axes.type) << NameOf(t.joint);
    EXPECT_LT(m.selected().discrepancy.rot_max_deg, 1e-5) << NameOf(t.joint);
    EXPECT_LT(m.selected().discrepancy.trans_max_mm, 1e-5) << NameOf(t.joint);
  }
}

TEST(PhantomFit, ForwardKinematicsOfTheFittedModelReproducesEveryPose) {
  const HandFit& fit = F().exact_fit;
  const auto axes = fit.SelectedAxes();
  for (size_t p = 1; p < F().truth.postures.size(); ++p) {
    const TruthPosture& posture = F().truth.postures[p];
    const auto poses =
        ForwardKinematics(axes, posture.poses[Index(Bone::kMC2)], fit.CoordinatesOf(posture.name));
    for (Bone b : F().truth.bones) {
      const Eigen::Vector3d& c = F().truth.centroids[Index(b)];
      EXPECT_LT(RadToDeg(AngDist(poses[Index(b)].rotation, posture.poses[Index(b)].rotation)), 1e-4)
          << posture.name << " " << NameOf(b);
      EXPECT_LT((poses[Index(b)] * c - posture.poses[Index(b)] * c).norm(), 1e-4)
          << posture.name << " " << NameOf(b);
    }
  }
}

TEST(PhantomFit, FingerChainsAgreeWithTheJointFits) {
  ASSERT_EQ(F().exact_chains.size(), 5u);
  for (const FingerChainFit& chain : F().exact_chains) {
    EXPECT_EQ(chain.postures.size(), F().truth.postures.size() - 1);
    EXPECT_LT(chain.rot_mean_deg, 1e-4) << chain.finger;
    EXPECT_LT(chain.trans_mean_mm, 1e-4) << chain.finger;
    for (const ChainPostureFit& p : chain.postures) {
      const JointCoordinates q = F().exact_fit.CoordinatesOf(p.posture);
      for (size_t k = 0; k < chain.joints.size(); ++k) {
        for (size_t c = 0; c < p.angles[k].size(); ++c) {
          EXPECT_NEAR(RadToDeg(p.angles[k][c]), RadToDeg(q[Index(chain.joints[k])][c]), 1e-3)
              << p.posture << " " << NameOf(chain.joints[k]);
        }
      }
    }
  }
  // With noise, a chain explains every bone of its finger to about the noise.
  for (const FingerChainFit& chain : F().noisy_chains) {
    EXPECT_LT(chain.rot_mean_deg, kNoiseDeg) << chain.finger;
    EXPECT_LT(chain.trans_mean_mm, 3 * kNoiseMm) << chain.finger;
    for (const ChainPostureFit& p : chain.postures) {
      EXPECT_EQ(p.residuals.size(), chain.bones.size());
    }
  }
}

TEST(PhantomFit, JointsWithTooFewPosturesAreLeftOut) {
  PoseSet few;
  for (const char* posture : {"p01", "p02"}) {
    for (Bone b : F().truth.bones) few.Add(posture, b, *F().exact.Find(posture, b));
  }
  ThreadPool pool;
  Progress& progress = NoProgress();
  HandFitOptions o;
  o.joint.loocv = false;
  const HandFit fit = FitHand(few, o, pool, progress).value();
  EXPECT_EQ(fit.dof, 0);
  for (const JointModel& m : fit.joints) EXPECT_FALSE(m.fitted);
}

// A left hand (the phantom mirrored) is fitted as a right one is: the same types, roles and
// signs (flexion positive), its ranges exactly those of the truth, and its frame left-handed.
TEST(PhantomFit, ALeftHandIsFittedWithTheRightHandsConventions) {
  ThreadPool pool;
  PhantomOptions options;
  options.model.sdf_spacing_mm = 1.0;
  options.left_hand = true;
  const PhantomTruth left = SimulateTruth(options, pool).value();
  ASSERT_TRUE(left.left_hand);
  // The mirror image of the right hand's truth: MC1 lies on the other side of MC3.
  const double right_side =
      F().truth.centroids[Index(Bone::kMC1)].x() - F().truth.centroids[Index(Bone::kMC3)].x();
  const double left_side =
      left.centroids[Index(Bone::kMC1)].x() - left.centroids[Index(Bone::kMC3)].x();
  EXPECT_LT(right_side * left_side, 0);
  EXPECT_NEAR(left_side, -right_side, 1e-9);

  HandFitOptions o;
  o.limits = kNearNoise;
  o.joint.loocv = false;
  const PoseSet poses = TruthPoses(left);
  const HandFit fit = FitHand(poses, o, pool, NoProgress()).value();
  const HandFrame& f = fit.frame;
  EXPECT_LT(f.radial.dot(f.distal.cross(f.palmar)), -0.99) << "a left hand's frame";
  for (const JointTruth& t : left.joints)
    EXPECT_EQ(fit.joints[Index(t.joint)].type, t.axes.type) << NameOf(t.joint);
  ExpectTheTruthsCoordinates(left, fit, 1e-3);
}

// Eq. 13 on rotations by angles that carry the rotations' error is least squares on
// regressors with error, which draws an axis towards the bones by as much as the joint turns
// little against that error (regression dilution). The corrected least squares
// (AxisPositionOptions) places the hinges that turn least - the intermetacarpal joints - as
// far from the truth as the noise allows, not further.
TEST(AxisPositions, AJointThatTurnsLittleIsNotDrawnTowardsItsBones) {
  JointFitOptions corrected, plain;
  corrected.loocv = plain.loocv = false;
  plain.positions.correct_angle_error = false;
  double error[2] = {0, 0};  // mm, summed: corrected, plain
  int fits = 0;
  for (const JointTruth& t : F().truth.joints) {
    const std::array<double, 2> range = CoveredRangeDeg(F().truth, t.joint, 0);
    if (t.axes.type != JointType::k1a || range[1] - range[0] > 30) continue;
    for (uint64_t seed = 1; seed <= 10; ++seed) {
      const PoseSet poses = NoisyTruthPoses(F().truth, DegToRad(kNoiseDeg), kNoiseMm, 100 + seed);
      const JointObservations obs = ObserveJoint(poses, t.joint);
      const Eigen::Vector3d at = JointReferencePoint(obs);
      int k = 0;
      for (const JointFitOptions* o : {&corrected, &plain}) {
        const JointAxis a = FitJointType(obs, JointType::k1a, *o).axes.axes[0];
        error[k++] += AxisOffsetNear(a, t.axes.axes[0], at);
      }
      ++fits;
    }
  }
  ASSERT_GE(fits, 20);  // IMC3, IMC4, IMC5
  std::printf("hinges of <= 30 deg: axis offset %.2f mm corrected, %.2f mm as eq. 13 writes it\n",
              error[0] / fits, error[1] / fits);
  EXPECT_LT(error[0], 0.6 * error[1]);
}

// Every axis says how well it is known (a bootstrap over the postures), and the 95 % regions
// are calibrated: over noise seeds and two noise levels the true axis lies inside its fitted
// axis's direction cone, and passes within its position radius, for at least 90 % of axes.
TEST(AxisUncertainty, NinetyFivePercentRegionsHoldTheTrueAxes) {
  ThreadPool pool;
  HandFitOptions o;
  o.limits = kNearNoise;
  o.joint.loocv = false;
  for (const JointTruth& t : F().truth.joints) o.pinned[Index(t.joint)] = t.axes.type;
  int axes = 0, in_cone = 0, in_radius = 0;
  double mean_cone[2] = {0, 0};
  const double noise_deg[2] = {0.75, kNoiseDeg};
  for (int level = 0; level < 2; ++level) {
    for (uint64_t seed : {21, 22, 23}) {
      const PoseSet poses = NoisyTruthPoses(F().truth, DegToRad(noise_deg[level]),
                                            kNoiseMm * noise_deg[level] / kNoiseDeg, seed);
      const HandFit fit = FitHand(poses, o, pool, NoProgress()).value();
      for (const JointTruth& t : F().truth.joints) {
        const JointTypeFitResult& s = fit.joints[Index(t.joint)].selected();
        ASSERT_EQ(s.uncertainty.size(), s.axes.axes.size()) << NameOf(t.joint);
        const Eigen::Vector3d joint_point =
            0.5 * (F().truth.centroids[Index(InfoOf(t.joint).parent)] +
                   F().truth.centroids[Index(InfoOf(t.joint).child)]);
        for (size_t k = 0; k < s.axes.axes.size(); ++k) {
          const AxisUncertainty& u = s.uncertainty[k];
          EXPECT_EQ(u.resamples, o.bootstrap.resamples);
          EXPECT_GT(u.direction_deg_95, 0.0);
          const JointAxis& fitted = s.axes.axes[k];
          const JointAxis& truth = t.axes.axes[k];
          const double angle = RadToDeg(AxisAngle(fitted.direction, truth.direction));
          // The true line, seen from the fitted axis's point nearest the joint.
          const double offset = AxisOffsetNear(truth, fitted, joint_point);
          ++axes;
          in_cone += angle <= u.direction_deg_95;
          in_radius += offset <= u.position_mm_95;
          mean_cone[level] += u.direction_deg_95;
        }
      }
    }
  }
  std::printf(
      "%d axes: %d in their 95 %% cone, %d within their 95 %% radius; mean cone %.2f deg "
      "at %.2f deg noise, %.2f deg at %.2f deg\n",
      axes, in_cone, in_radius, mean_cone[0] / (axes / 2), noise_deg[0], mean_cone[1] / (axes / 2),
      noise_deg[1]);
  EXPECT_GE(in_cone, 0.9 * axes);
  EXPECT_GE(in_radius, 0.9 * axes);
  EXPECT_GT(mean_cone[1], 1.5 * mean_cone[0]) << "more noise, wider cones";
}

// A fit is the same to the bit whatever the number of threads: every bootstrap resample draws
// from its own seed, and every Ceres problem keeps its parameter blocks in one buffer, so
// their elimination order does not depend on where the heap put them (solver_support.h).
TEST(FitHand, IsTheSameToTheBitForAnyNumberOfThreads) {
  HandFitOptions o;
  o.limits = kNearNoise;
  o.bootstrap.resamples = 40;
  ThreadPool one(1), two(2);
  const HandFit a = FitHand(F().noisy, o, one, NoProgress()).value();
  const HandFit b = FitHand(F().noisy, o, two, NoProgress()).value();
  const HandFit c = FitHand(F().noisy, o, two, NoProgress()).value();
  int axes = 0, cross_validated = 0;
  for (size_t j = 0; j < a.joints.size(); ++j) {
    if (!a.joints[j].fitted) continue;
    for (const HandFit* other : {&b, &c}) {
      ASSERT_EQ(a.joints[j].type, other->joints[j].type);
      for (size_t t = 0; t < a.joints[j].candidates.size(); ++t) {
        const JointTypeFitResult& x = a.joints[j].candidates[t];
        const JointTypeFitResult& y = other->joints[j].candidates[t];
        EXPECT_EQ(x.cost, y.cost) << NameOf(x.joint) << " " << NameOf(x.type);
        EXPECT_EQ(x.chi_square, y.chi_square);
        EXPECT_EQ(x.angles, y.angles);
        ASSERT_EQ(x.loocv.has_value(), y.loocv.has_value());
        if (x.loocv) {
          EXPECT_EQ(x.loocv->rot_mean_deg, y.loocv->rot_mean_deg);
          cross_validated += other == &b;
        }
        for (size_t k = 0; k < x.axes.axes.size(); ++k) {
          EXPECT_EQ(x.axes.axes[k].direction, y.axes.axes[k].direction);
          EXPECT_EQ(x.axes.axes[k].point, y.axes.axes[k].point);
        }
      }
      const auto& ua = a.joints[j].selected().uncertainty;
      const auto& ub = other->joints[j].selected().uncertainty;
      ASSERT_EQ(ua.size(), ub.size());
      for (size_t k = 0; k < ua.size(); ++k, axes += other == &b) {
        EXPECT_EQ(ua[k].direction_deg_95, ub[k].direction_deg_95);
        EXPECT_EQ(ua[k].position_mm_95, ub[k].position_mm_95);
      }
    }
  }
  EXPECT_GT(axes, 18);
  EXPECT_GE(cross_validated, 18);
}

}  // namespace
}  // namespace handkin
