// Fitting benchmark: the whole hand (18 joints x 8 types, with leave-one-out cross-validation)
// on the phantom's true poses with registration-like error, timed on this machine, and the
// fitted axes' accuracy against the truth beside the closed-form SARA / SCoRE estimates.
//
//   fitting_bench [--postures 50] [--seeds 3] [--noise-deg 1.5] [--noise-mm 0.15] [--threads N]
//                 [--per-type] [--coverage N] [--efficiency N]
//
// Times are wall-clock ("real") and the process's CPU time ("user", both cores together);
// --per-type adds one thread's time per joint type, summed over the 18 joints, with and
// without the cross-validation: where the whole-hand time goes. --coverage N instead fits
// seeds 1..N with every type pinned to the truth and prints, per axis, how often the truth
// lies inside its 95 % bootstrap region, and how far out (error over the region's size).
// --efficiency N fits N noise draws with each joint's true type, as the model fits its selected
// type, and prints every axis's RMS error beside its Cramer-Rao bound (axis_bound.h): what the
// poses hold, whatever the estimator.
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <ctime>
#include <map>

#include "core/fitting/chain_fit.h"
#include "core/fitting/closed_form.h"
#include "core/fitting/hand_fit.h"
#include "core/geometry/rotation.h"
#include "core/phantom/phantom.h"
#include "core/phantom/truth_poses.h"
#include "core/util/statistics.h"
#include "core/util/thread_pool.h"
#include "tests/support/axis_bound.h"

namespace handkin {
namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// Wall-clock and CPU seconds of one piece of work.
struct Timed {
  double real = 0, user = 0;
};

template <typename F>
Timed Time(F&& work) {
  const auto start = std::chrono::steady_clock::now();
  const std::clock_t cpu = std::clock();
  work();
  return {Seconds(start), static_cast<double>(std::clock() - cpu) / CLOCKS_PER_SEC};
}

std::string RealUser(const std::vector<Timed>& t) {
  double real = 0, user = 0;
  for (const Timed& x : t) real += x.real, user += x.user;
  const double n = t.empty() ? 1.0 : static_cast<double>(t.size());
  return fmt::format("{:.2f} s / {:.2f} s", real / n, user / n);
}

// The phantom's true kinematics for `postures` postures (the poses do not depend on the
// surfaces' sampling, so a coarse one).
PhantomTruth BenchTruth(int postures, ThreadPool& pool) {
  PhantomOptions options;
  options.postures.count = postures;
  options.model.sdf_spacing_mm = 1.0;
  return SimulateTruth(options, pool).value();
}

// How far a fitted axis is from the true one: direction (deg) and line offset at the true
// axis's point nearest `at` (mm).
struct AxisError {
  double deg, mm;
};
AxisError ErrorOf(const JointAxis& fitted, const JointAxis& truth, const Eigen::Vector3d& at) {
  return {RadToDeg(AxisAngle(fitted.direction, truth.direction)),
          AxisOffsetNear(fitted, truth, at)};
}

// How far the truth turns about axis k of a joint over the postures (the reference's 0
// included), in degrees; a coupled axis turns with its coupling times the first's angle.
double RangeOfMotionDeg(const PhantomTruth& truth, const JointTruth& t, size_t k) {
  double lo = 0, hi = 0;
  for (const TruthPosture& p : truth.postures) {
    const std::vector<double>& q = p.coordinates[Index(t.joint)];
    const double v = RadToDeg(k < q.size() ? q[k] : (q.empty() ? 0.0 : q[0] * t.axes.coupling));
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  return hi - lo;
}

// The truth's posture named `name`; null where the truth has none.
const TruthPosture* TruthPostureNamed(const PhantomTruth& truth, const std::string& name) {
  const auto p = std::find_if(truth.postures.begin(), truth.postures.end(),
                              [&](const TruthPosture& tp) { return tp.name == name; });
  return p == truth.postures.end() ? nullptr : &*p;
}

// The Cramer-Rao bound of a hinge's direction from its rotations alone (what eq. 11 and SARA
// see): a tilt e of the axis turns posture j's modelled rotation by |e| 2 sin(theta_j / 2)
// across it, each of whose two components has variance 1 / (3 w_rj), so the tilt's two
// components have variance 1 / sum_j 3 w_rj (2 - 2 cos theta_j) each - the returned sigma, in
// degrees. The error's length is then Rayleigh: mean 1.25 sigma, 95th percentile 2.45 sigma.
double HingeRotationBoundDeg(const PhantomTruth& truth, const JointTruth& t,
                             const JointObservations& obs) {
  double information = 0;
  for (const JointObservation& row : obs.rows) {
    const TruthPosture* p = TruthPostureNamed(truth, row.posture);
    if (!p) continue;
    information += 3 * row.w_r * (2 - 2 * std::cos(p->coordinates[Index(t.joint)][0]));
  }
  return RadToDeg(1 / std::sqrt(information));
}

// One joint's axes against the truth, a line each: its own range of motion, the fit's and
// SARA's (`sara`) errors, the 95 % region and whether the truth lies inside it.
std::string PerAxisRows(const PhantomTruth& truth, const JointTruth& t, const JointModel& m,
                        const JointTypeFitResult& r, const JointAxis& sara,
                        const Eigen::Vector3d& at) {
  std::string out;
  for (size_t k = 0; k < t.axes.axes.size(); ++k) {
    const JointAxis& truth_axis = t.axes.axes[k];
    std::string fit = "-", region = "-", inside = "-";
    if (m.type == t.axes.type && k < r.axes.axes.size()) {
      const auto [deg, mm] = ErrorOf(r.axes.axes[k], truth_axis, at);
      fit = fmt::format("{:.2f} / {:.2f}", deg, mm);
      if (k < r.uncertainty.size()) {
        const AxisUncertainty& u = r.uncertainty[k];
        region = fmt::format("{:.2f} / {:.2f}", u.direction_deg_95, u.position_mm_95);
        inside = deg <= u.direction_deg_95 && mm <= u.position_mm_95 ? "yes" : "no";
      }
    }
    const AxisError closed = ErrorOf(sara, truth_axis, at);
    const std::string closed_form =
        k == 0 ? fmt::format("{:.2f} / {:.2f}", closed.deg, closed.mm) : "-";
    out += fmt::format("{:<6} {:>4} {:>8.0f} {:>16} {:>16} {:>16}  {}\n", NameOf(t.joint), k,
                       RangeOfMotionDeg(truth, t, k), fit, closed_form, region, inside);
  }
  return out;
}

// One thread's time per joint type over every joint, with and without the cross-validation.
void PrintPerType(const PoseSet& poses) {
  fmt::print("\nper joint type, 18 joints, one thread: fit / with LOOCV (real seconds)\n");
  for (int t = 0; t < kJointTypeCount; ++t) {
    const auto type = static_cast<JointType>(t);
    JointFitOptions o;
    double fit = 0, loocv = 0;
    for (const JointInfo& j : AllJoints()) {
      const JointObservations obs = ObserveJoint(poses, j.joint);
      o.loocv = false;
      fit += Time([&] { (void)FitJointType(obs, type, o); }).real;
      o.loocv = true;
      loocv += Time([&] { (void)FitJointType(obs, type, o); }).real;
    }
    fmt::print("  {:<5} {:6.2f} s {:6.2f} s\n", NameOf(type), fit, loocv);
  }
}

double Rms(const std::vector<double>& v) {
  double sum = 0;
  for (double x : v) sum += x * x;
  return v.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(v.size()));
}

// Axis k's bound; null where the bound is singular or its model is not the phantom's.
const AxisBound* BoundOf(const JointBound& b, size_t k) {
  return k < b.axes.size() && b.model_mismatch < 1e-9 ? &b.axes[k] : nullptr;
}

struct Errors {
  std::vector<double> fit_deg, sara_deg, fit_mm, sara_mm;
};

void Row(const std::string& figure, const std::string& value, const std::string& target = "") {
  fmt::print("{:<52} {:>14}  {}\n", figure, value, target);
}

std::string MeanMax(const std::vector<double>& v, const char* unit) {
  if (v.empty()) return "-";
  return fmt::format("{:.2f}/{:.2f} {}", Mean(v), *std::max_element(v.begin(), v.end()), unit);
}

// The calibration of the axis bootstrap over `seeds` noise draws, the types pinned to the
// truth (so that selection does not decide which axes are judged): per axis the share of
// seeds whose truth lies inside its 95 % cone and radius, and the 95th percentile over seeds
// of error / region size (1 where calibrated).
int Coverage(int postures, int seeds, double noise_deg, double noise_mm, int threads) {
  ThreadPool pool(threads);
  const PhantomTruth truth = BenchTruth(postures, pool);
  HandFitOptions o;
  o.limits = {3.0, 1.5};
  o.joint.loocv = false;
  o.bootstrap.resamples = 200;
  for (const JointTruth& t : truth.joints) o.pinned[Index(t.joint)] = t.axes.type;
  struct Judged {
    std::vector<double> cone, radius;                            // error / region size, per seed
    std::vector<double> deg, mm;                                 // error, per seed
    std::vector<double> paper_deg, paper_mm, sara_deg, sara_mm;  // two-stage and SARA errors
  };
  std::map<std::pair<Joint, size_t>, Judged> judged;
  std::map<Joint, JointBound> bounds;              // of the truth, the same for every seed
  std::vector<double> long_deg, long_mm;           // hinges whose range exceeds 60 deg, every seed
  std::vector<double> long_bound;                  // their HingeRotationBoundDeg
  std::vector<double> centre_model, centre_score;  // intersecting two-axis joints, every seed
  for (int seed = 1; seed <= seeds; ++seed) {
    const PoseSet poses =
        NoisyTruthPoses(truth, DegToRad(noise_deg), noise_mm, static_cast<uint64_t>(seed));
    const HandFit fit = FitHand(poses, o, pool, NoProgress()).value();
    for (const JointTruth& t : truth.joints) {
      const JointModel& m = fit.joints[Index(t.joint)];
      const JointTypeFitResult& r = m.selected();
      const JointTypeFitResult& paper = m.candidates[static_cast<int>(m.type)];
      const JointObservations obs = ObserveJoint(poses, t.joint);
      const Eigen::Vector3d at = JointReferencePoint(obs);
      if (seed == 1)
        bounds[t.joint] = JointAxisBound(truth, t.joint, DegToRad(noise_deg), noise_mm, at);
      if (InfoOf(t.axes.type).axes == 2 && InfoOf(t.axes.type).intersecting) {
        centre_model.push_back((r.axes.axes[0].point - t.axes.axes[0].point).norm());
        centre_score.push_back((ScoreCentre(obs) - t.axes.axes[0].point).norm());
      }
      for (size_t k = 0; k < r.uncertainty.size(); ++k) {
        const auto [deg, mm] = ErrorOf(r.axes.axes[k], t.axes.axes[k], at);
        Judged& j = judged[{t.joint, k}];
        const AxisError two_stage = ErrorOf(paper.axes.axes[k], t.axes.axes[k], at);
        j.paper_deg.push_back(two_stage.deg);
        j.paper_mm.push_back(two_stage.mm);
        if (t.axes.type == JointType::k1a && RangeOfMotionDeg(truth, t, 0) > 60) {
          long_deg.push_back(deg);
          long_mm.push_back(mm);
          long_bound.push_back(HingeRotationBoundDeg(truth, t, obs));
        }
        if (k == 0) {
          const AxisError sara = ErrorOf(SaraAxis(obs), t.axes.axes[0], at);
          j.sara_deg.push_back(sara.deg);
          j.sara_mm.push_back(sara.mm);
        }
        j.cone.push_back(deg / r.uncertainty[k].direction_deg_95);
        j.radius.push_back(mm / r.uncertainty[k].position_mm_95);
        j.deg.push_back(deg);
        j.mm.push_back(mm);
      }
    }
  }
  fmt::print(
      "axis bootstrap calibration: {} postures, {:.2f} deg / {:.2f} mm, {} seeds, types "
      "pinned; mean errors deg / mm of the model (refined), the two-stage fit and SARA; RMS "
      "errors of the model and their Cramer-Rao bound (tests/support/axis_bound.h)\n"
      "{:<6} {:>4} {:>12} {:>12} {:>14} {:>14} {:>13} {:>13} {:>13} {:>13} {:>13}\n",
      postures, noise_deg, noise_mm, seeds, "joint", "axis", "in cone", "in radius", "p95 err/cone",
      "p95 err/radius", "model", "two-stage", "SARA", "model RMS", "bound RMS");
  int all = 0, in_cone = 0, in_radius = 0, first_axes = 0, worse_than_sara = 0;
  // Further than SARA: the mean paired difference over seeds above twice its standard error.
  const auto further = [](const std::vector<double>& a, const std::vector<double>& b) {
    std::vector<double> d;
    for (size_t i = 0; i < a.size(); ++i) d.push_back(a[i] - b[i]);
    const double mean = Mean(d);
    double var = 0;
    for (double x : d) var += (x - mean) * (x - mean);
    const double se = std::sqrt(var / static_cast<double>(d.size() * (d.size() - 1)));
    return d.size() > 1 && mean > 2 * se;
  };
  for (const auto& [key, j] : judged) {
    if (!j.sara_deg.empty()) {
      ++first_axes;
      worse_than_sara += further(j.deg, j.sara_deg) || further(j.mm, j.sara_mm);
    }
    const auto inside = [](const std::vector<double>& v) {
      return static_cast<int>(std::count_if(v.begin(), v.end(), [](double x) { return x <= 1; }));
    };
    all += static_cast<int>(j.cone.size());
    in_cone += inside(j.cone);
    in_radius += inside(j.radius);
    const auto pair = [](const std::vector<double>& deg, const std::vector<double>& mm) {
      return deg.empty() ? std::string("-") : fmt::format("{:.2f} / {:.2f}", Mean(deg), Mean(mm));
    };
    const AxisBound* b = BoundOf(bounds[key.first], key.second);
    fmt::print(
        "{:<6} {:>4} {:>9} / {} {:>9} / {} {:>14.2f} {:>14.2f} {:>13} {:>13} {:>13} {:>13} "
        "{:>13}\n",
        NameOf(key.first), key.second, inside(j.cone), j.cone.size(), inside(j.radius),
        j.radius.size(), Percentile(j.cone, 0.95), Percentile(j.radius, 0.95), pair(j.deg, j.mm),
        pair(j.paper_deg, j.paper_mm), pair(j.sara_deg, j.sara_mm),
        fmt::format("{:.2f} / {:.2f}", Rms(j.deg), Rms(j.mm)),
        b ? fmt::format("{:.2f} / {:.2f}", b->direction_deg_rms, b->position_mm_rms) : "-");
  }
  Row("true axes inside their 95 % cone / radius",
      fmt::format("{} / {} of {}", in_cone, in_radius, all), ">= 90 %");
  Row("first axes further than SARA (paired, > 2 s.e.)",
      fmt::format("{} of {}", worse_than_sara, first_axes), "0");
  if (!centre_model.empty()) {
    Row("MCP centres, model / SCoRE (mean mm)",
        fmt::format("{:.3f} / {:.3f}", Mean(centre_model), Mean(centre_score)),
        further(centre_model, centre_score) ? "further (paired, > 2 s.e.)" : "not further");
  }
  const auto spread = [](const std::vector<double>& v, const char* unit) {
    return fmt::format("{:.2f}/{:.2f}/{:.2f} {}", Mean(v), Percentile(v, 0.95),
                       *std::max_element(v.begin(), v.end()), unit);
  };
  if (!long_deg.empty()) {
    Row("hinges with ROM > 60 deg: direction mean/p95/max", spread(long_deg, "deg"), "<= 0.5");
    Row("hinges with ROM > 60 deg: offset mean/p95/max", spread(long_mm, "mm"), "<= 0.2");
    double sum = 0, squares = 0;
    for (double b : long_bound) {
      sum += b;
      squares += b * b;
    }
    const double n = static_cast<double>(long_bound.size());
    Row("  their Cramer-Rao bound from rotations: mean/p95",
        fmt::format("{:.2f}/{:.2f} deg", 1.2533 * sum / n, 2.4477 * std::sqrt(squares / n)));
  }
  return 0;
}

// The estimator against the bound over `draws` noise draws (seeds 1..draws): each joint's
// true type fitted as FitHand fits a selected type (eq. 11, eq. 13, then rotations and
// translations together), no cross-validation, no bootstrap. Per axis the RMS errors, the
// bound's, their ratio, the share of draws within the 0.5 deg / 0.2 mm, and how many
// postures the bound would need to come down to 0.5 deg (it falls as 1 / sqrt(postures)).
// One noise draw's axis errors, by joint and axis.
using DrawErrors = std::map<std::pair<Joint, size_t>, AxisError>;

// Seeds 1..draws, each joint's true type fitted as FitHand fits a selected type.
std::vector<DrawErrors> FitDraws(const PhantomTruth& truth, int draws, double noise_deg,
                                 double noise_mm, ThreadPool& pool) {
  std::vector<DrawErrors> results(static_cast<size_t>(draws));
  pool.Run(draws, [&](int64_t d) {
    const PoseSet poses =
        NoisyTruthPoses(truth, DegToRad(noise_deg), noise_mm, static_cast<uint64_t>(d + 1));
    JointFitOptions o;
    o.loocv = false;
    for (const JointTruth& t : truth.joints) {
      const JointObservations obs = ObserveJoint(poses, t.joint);
      const JointTypeFitResult fit = RefineJointType(obs, FitJointType(obs, t.axes.type, o), o);
      const Eigen::Vector3d at = JointReferencePoint(obs);
      for (size_t k = 0; k < t.axes.axes.size() && k < fit.axes.axes.size(); ++k)
        results[static_cast<size_t>(d)][{t.joint, k}] =
            ErrorOf(fit.axes.axes[k], t.axes.axes[k], at);
    }
  });
  return results;
}

int Efficiency(int postures, int draws, double noise_deg, double noise_mm, int threads) {
  ThreadPool pool(threads);
  const PhantomTruth truth = BenchTruth(postures, pool);
  const std::vector<DrawErrors> results = FitDraws(truth, draws, noise_deg, noise_mm, pool);
  fmt::print(
      "estimator vs Cramer-Rao bound: {} postures, {:.2f} deg / {:.2f} mm per pose, {} draws, "
      "true types\n{:<6} {:>4} {:>7} {:>15} {:>15} {:>13} {:>15} {:>17}\n",
      postures, noise_deg, noise_mm, draws, "joint", "axis", "ROM deg", "RMS deg / mm",
      "bound deg / mm", "ratio", "within 0.5/0.2", "postures for 0.5");
  int axes = 0, efficient = 0;
  double worst = 0;
  for (const JointTruth& t : truth.joints) {
    const Eigen::Vector3d at = JointReferencePoint(ObserveJoint(TruthPoses(truth, 0, 0), t.joint));
    const JointBound bound = JointAxisBound(truth, t.joint, DegToRad(noise_deg), noise_mm, at);
    for (size_t k = 0; k < t.axes.axes.size(); ++k) {
      std::vector<double> deg, mm;
      int within = 0;
      for (const DrawErrors& d : results) {
        const auto e = d.find({t.joint, k});
        if (e == d.end()) continue;
        deg.push_back(e->second.deg);
        mm.push_back(e->second.mm);
        within += e->second.deg <= 0.5 && e->second.mm <= 0.2;
      }
      const AxisBound* b = BoundOf(bound, k);
      const double rom = RangeOfMotionDeg(truth, t, k);
      std::string ratio = "-", needed = "-";
      if (b) {
        const double rd = Rms(deg) / b->direction_deg_rms, rm = Rms(mm) / b->position_mm_rms;
        ratio = fmt::format("{:.2f} / {:.2f}", rd, rm);
        ++axes;
        efficient += rd <= 1.25 && rm <= 1.25;
        worst = std::max({worst, rd, rm});
        if (rom > 60)
          needed =
              fmt::format("{:.0f}", std::ceil(postures * std::pow(b->direction_deg_rms / 0.5, 2)));
      }
      fmt::print("{:<6} {:>4} {:>7.0f} {:>15} {:>15} {:>13} {:>11} / {} {:>17}\n", NameOf(t.joint),
                 k, rom, fmt::format("{:.2f} / {:.2f}", Rms(deg), Rms(mm)),
                 b ? fmt::format("{:.2f} / {:.2f}", b->direction_deg_rms, b->position_mm_rms) : "-",
                 ratio, within, deg.size(), needed);
    }
  }
  Row("axes within 1.25 x their bound (direction and position)",
      fmt::format("{} of {}", efficient, axes));
  Row("largest RMS error / bound", fmt::format("{:.2f}", worst), "1 = efficient");
  return 0;
}

int Run(int postures, int seeds, double noise_deg, double noise_mm, int threads, bool per_type) {
  ThreadPool pool(threads);
  Progress& progress = NoProgress();
  const PhantomTruth truth = BenchTruth(postures, pool);
  fmt::print(
      "fitting: {} postures, error per pose {:.2f} deg / {:.2f} mm RMS, {} seeds, {} "
      "threads\n",
      postures, noise_deg, noise_mm, seeds, pool.concurrency());

  std::string per_axis;  // seed 1's table
  std::vector<Timed> full_s, no_loocv_s, no_outlier_s, loocv_only_s;
  std::vector<double> bootstrap_s, chain_s, loocv_ratio;
  std::vector<double> left_out;  // (joint, posture) pairs the outlier test left out, per seed
  int axes_judged = 0, axes_in_cone = 0, axes_in_radius = 0;
  Errors hinge, hinge_large, mcp_flexion;
  std::vector<double> centre_fit, centre_score, true_structure;
  std::vector<double> angle_refined, angle_two_stage;  // per hinge and posture, deg
  std::array<std::vector<double>, 3> preset_dof;
  for (int seed = 1; seed <= seeds; ++seed) {
    const PoseSet poses =
        NoisyTruthPoses(truth, DegToRad(noise_deg), noise_mm, static_cast<uint64_t>(seed));
    HandFitOptions o;
    o.limits = {3.0, 1.5};
    HandFit fit;
    full_s.push_back(Time([&] { fit = FitHand(poses, o, pool, progress).value(); }));
    auto start = std::chrono::steady_clock::now();
    const auto chains = FitFingerChains(fit, poses, {}, pool);
    chain_s.push_back(Seconds(start));
    o.bootstrap.resamples = 0;
    loocv_only_s.push_back(Time([&] { (void)FitHand(poses, o, pool, progress).value(); }));
    o.joint.loocv = false;
    no_loocv_s.push_back(Time([&] { (void)FitHand(poses, o, pool, progress).value(); }));
    o.joint.outliers.enabled = false;
    no_outlier_s.push_back(Time([&] { (void)FitHand(poses, o, pool, progress).value(); }));
    o.joint.outliers.enabled = true;
    int pairs = 0;
    for (const JointModel& m : fit.joints)
      if (m.fitted) pairs += static_cast<int>(m.selected().left_out.size());
    left_out.push_back(pairs);
    o.bootstrap.resamples = 200;
    start = std::chrono::steady_clock::now();
    (void)FitHand(poses, o, pool, progress).value();
    bootstrap_s.push_back(Seconds(start) - no_loocv_s.back().real);
    if (per_type && seed == 1) PrintPerType(poses);

    int matches = 0;
    for (const JointTruth& t : truth.joints) {
      const JointModel& m = fit.joints[Index(t.joint)];
      matches += m.type == t.axes.type;
      // The model's own (refined) fit where it selected the true type.
      const JointTypeFitResult& r =
          m.type == t.axes.type ? m.selected() : m.candidates[static_cast<int>(t.axes.type)];
      // Cross-validated only where the rule may choose it (a simpler type can meet the limits);
      // the candidate, the two-stage fit whose residuals the cross-validation is of.
      const JointTypeFitResult& paper_fit = m.candidates[static_cast<int>(t.axes.type)];
      if (paper_fit.loocv)
        loocv_ratio.push_back(paper_fit.loocv->rot_mean_deg / paper_fit.discrepancy.rot_mean_deg);
      const JointObservations obs = ObserveJoint(poses, t.joint);
      const Eigen::Vector3d at = JointReferencePoint(obs);
      // The 95 % regions of the selected type, where it is the true one: do they hold the truth?
      for (size_t k = 0; m.type == t.axes.type && k < r.uncertainty.size(); ++k) {
        ++axes_judged;
        const auto [deg, mm] = ErrorOf(r.axes.axes[k], t.axes.axes[k], at);
        axes_in_cone += deg <= r.uncertainty[k].direction_deg_95;
        axes_in_radius += mm <= r.uncertainty[k].position_mm_95;
      }
      const JointAxis sara = SaraAxis(obs);
      if (seed == 1) per_axis += PerAxisRows(truth, t, m, r, sara, at);
      const JointAxis& a = r.axes.axes[0];
      const JointAxis& truth_axis = t.axes.axes[0];
      const AxisError fit_error = ErrorOf(a, truth_axis, at),
                      sara_error = ErrorOf(sara, truth_axis, at);
      auto add = [&](Errors& e) {
        e.fit_deg.push_back(fit_error.deg);
        e.sara_deg.push_back(sara_error.deg);
        e.fit_mm.push_back(fit_error.mm);
        e.sara_mm.push_back(sara_error.mm);
      };
      if (t.axes.type == JointType::k1a && m.type == t.axes.type) {
        // Each posture's hinge angle against the truth: refined, and the two-stage candidate.
        const JointTypeFitResult& paper = m.candidates[static_cast<int>(m.type)];
        for (size_t j = 0; j < r.postures.size(); ++j) {
          const TruthPosture* p = TruthPostureNamed(truth, r.postures[j]);
          if (!p || r.angles[j].empty() || paper.angles[j].empty()) continue;
          const double q = p->coordinates[Index(t.joint)][0];
          angle_refined.push_back(RadToDeg(std::abs(r.angles[j][0] - q)));
          angle_two_stage.push_back(RadToDeg(std::abs(paper.angles[j][0] - q)));
        }
      }
      if (t.axes.type == JointType::k1a) {
        add(hinge);
        if (RangeOfMotionDeg(truth, t, 0) > 60) add(hinge_large);
      }
      if (t.axes.type == JointType::k2oia) {
        add(mcp_flexion);
        centre_fit.push_back((a.point - truth_axis.point).norm());
        centre_score.push_back((ScoreCentre(obs) - truth_axis.point).norm());
      }
    }
    true_structure.push_back(matches);
    int k = 0;
    for (const char* preset : {"simple", "intermediate", "complex"}) {
      SelectTypes(fit, HandFitOptions::Preset(preset)->limits);
      preset_dof[k++].push_back(fit.dof);
    }
  }

  Row("whole hand, 18 joints x 8 types, LOOCV, bootstrap", RealUser(full_s), "real / user");
  Row("whole hand, 18 joints x 8 types, LOOCV", RealUser(loocv_only_s), "<= 4 s real");
  Row("whole hand without LOOCV or bootstrap", RealUser(no_loocv_s));
  Row("the same, outlier test off", RealUser(no_outlier_s));
  Row("(joint, posture) pairs left out, noise only", fmt::format("{:.1f}", Mean(left_out)));
  Row("axis bootstrap, 200 resamples of the selected types",
      fmt::format("{:.2f} s", Mean(bootstrap_s)), "<= 20 s");
  Row("true axes inside their 95 % cone / radius",
      fmt::format("{} / {} of {}", axes_in_cone, axes_in_radius, axes_judged), ">= 90 %");
  Row("finger chain fits (5 fingers)", fmt::format("{:.3f} s", Mean(chain_s)));
  Row("true types selected at (3 deg, 1.5 mm)", fmt::format("{:.1f} / 18", Mean(true_structure)));
  Row("DoF at simple / intermediate / complex",
      fmt::format("{:.0f} / {:.0f} / {:.0f}", Mean(preset_dof[0]), Mean(preset_dof[1]),
                  Mean(preset_dof[2])),
      "truth: 24");
  Row("LOOCV / full-data rot. error (true type, mean)", fmt::format("{:.3f}", Mean(loocv_ratio)),
      ">= 1");
  Row("hinge angle per posture, fit (refined)", MeanMax(angle_refined, "deg"));
  Row("hinge angle per posture, two-stage (eq. 11)", MeanMax(angle_two_stage, "deg"));
  Row("hinge axis direction, fit (mean/max)", MeanMax(hinge.fit_deg, "deg"));
  Row("hinge axis direction, SARA", MeanMax(hinge.sara_deg, "deg"));
  Row("hinge axis offset, fit", MeanMax(hinge.fit_mm, "mm"));
  Row("hinge axis offset, SARA", MeanMax(hinge.sara_mm, "mm"));
  Row("hinges with ROM > 60 deg: direction, fit", MeanMax(hinge_large.fit_deg, "deg"), "<= 0.5");
  Row("hinges with ROM > 60 deg: offset, fit", MeanMax(hinge_large.fit_mm, "mm"), "<= 0.2");
  Row("MCP flexion axis direction, fit", MeanMax(mcp_flexion.fit_deg, "deg"));
  Row("MCP flexion axis direction, SARA", MeanMax(mcp_flexion.sara_deg, "deg"));
  Row("MCP flexion axis offset, fit", MeanMax(mcp_flexion.fit_mm, "mm"), "<= 0.2");
  Row("MCP centre, fit (eq. 13)", MeanMax(centre_fit, "mm"));
  Row("MCP centre, SCoRE", MeanMax(centre_score, "mm"));

  fmt::print(
      "\nper axis (seed 1; the selected type's axes where it is the true type): own range of "
      "motion, error of the fit and of SARA (first axes), 95 % cone / radius, truth inside\n"
      "{:<6} {:>4} {:>8} {:>16} {:>16} {:>16}  {}\n{}",
      "joint", "axis", "ROM deg", "fit deg / mm", "SARA deg / mm", "cone / radius", "inside",
      per_axis);

  return 0;
}

}  // namespace
}  // namespace handkin

int main(int argc, char** argv) {
  CLI::App app{"fitting benchmark"};
  int postures = 50, seeds = 3, threads = 0, coverage = 0, efficiency = 0;
  bool per_type = false;
  double noise_deg = 1.5, noise_mm = 0.15;
  app.add_option("--postures", postures);
  app.add_option("--seeds", seeds);
  app.add_option("--noise-deg", noise_deg);
  app.add_option("--noise-mm", noise_mm);
  app.add_option("--threads", threads);
  app.add_flag("--per-type", per_type, "one thread's time per joint type");
  app.add_option("--coverage", coverage, "the bootstrap's calibration over N seeds instead");
  app.add_option("--efficiency", efficiency,
                 "the axes' RMS errors over N noise draws against their Cramer-Rao bound instead");
  CLI11_PARSE(app, argc, argv);
  if (efficiency > 0)
    return handkin::Efficiency(postures, efficiency, noise_deg, noise_mm, threads);
  if (coverage > 0) return handkin::Coverage(postures, coverage, noise_deg, noise_mm, threads);
  return handkin::Run(postures, seeds, noise_deg, noise_mm, threads, per_type);
}
