#include "core/fitting/hand_fit.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>

#include "core/fitting/axis_conventions.h"
#include "core/geometry/rotation.h"

namespace handkin {
namespace {

void Select(JointModel& m, const ModelLimits& limits, const std::optional<JointType>& pin,
            Selection rule) {
  const TypeChoice c =
      pin ? TypeChoice{*pin, MeetsLimits(m.candidates[static_cast<int>(*pin)].discrepancy, limits)}
          : ChooseType(m.candidates, rule, limits);
  m.type = c.type;
  m.pinned = pin.has_value();
  m.meets_limits = c.meets_limits;
  m.indistinguishable_from = IndistinguishableSimplerTypes(m.candidates, m.type);
}

}  // namespace

StatusOr<HandFitOptions> HandFitOptions::Preset(std::string_view name) {
  HandFitOptions o;
  if (name == "simple") {
    o.limits = {9, 6};
  } else if (name == "intermediate") {
    o.limits = {6, 3};
  } else if (name == "complex") {
    o.limits = {3, 2};
  } else if (name == "mocap") {
    o.limits = {6, 3};
    for (const JointInfo& j : AllJoints()) {
      o.pinned[Index(j.joint)] = j.kind == JointKind::kMCP ? JointType::k2oia : JointType::k1a;
    }
    o.pinned[Index(Joint::kCMC1)] = JointType::k2na;
    o.excluded[Index(Joint::kIMC3)] = o.excluded[Index(Joint::kIMC5)] = true;
    // Markers on skin move against the bone by millimetres, which a MoCap pose's sigma_t does
    // not hold: its translations are not to be trusted with the axes (refine_selected), and
    // the MRI-vs-MoCap comparison weighs both sources' residuals as the paper does (eq. 11).
    o.refine_selected = false;
  } else {
    return InvalidArgumentError(
        "preset-unknown",
        fmt::format("unknown preset '{}': use simple, intermediate, complex or mocap",
                    name.substr(0, 64)));
  }
  return o;
}

bool HandFitOptions::IsValid(std::string* why) const {
  if (!(limits.rot_deg > 0 && limits.rot_deg <= 180)) {
    *why = fmt::format("the rotational limit {} deg must lie in (0, 180]", limits.rot_deg);
    return false;
  }
  if (!(limits.trans_mm > 0 && limits.trans_mm <= 1000)) {
    *why = fmt::format("the translational limit {} mm must lie in (0, 1000]", limits.trans_mm);
    return false;
  }
  if (min_postures < 3) {
    *why = "a joint needs at least 3 postures to be fitted";
    return false;
  }
  if (selection == Selection::kBic && !weights.use_weights) {
    *why = "selection by bic needs the poses' confidences (not --unweighted)";
    return false;
  }
  if (selection == Selection::kLoocv && !joint.loocv) {
    *why = "selection by loocv needs the cross-validation";
    return false;
  }
  return joint.outliers.IsValid(why) && joint.positions.IsValid(why) && bootstrap.IsValid(why);
}

namespace {

// The options a selected type is refitted with, after selection (HandFitOptions::
// refine_selected) and in the bootstrap: from the postures its outlier test kept, once.
JointFitOptions RefitOptions(const HandFitOptions& options) {
  JointFitOptions refit = options.joint;
  refit.loocv = false;
  refit.outliers.enabled = false;
  refit.refine_jointly = refit.refine_jointly || options.refine_selected;
  return refit;
}

// Each fitted joint's selected type refined on rotations and translations together, one work
// item per joint; the two-stage fit's cross-validation is kept (it chose the type).
Status RefineSelectedTypes(HandFit& fit,
                           const std::array<JointObservations, kJointCount>& observations,
                           const HandFitOptions& options, ParallelFor& parallel,
                           Progress& progress) {
  if (!options.refine_selected || options.joint.refine_jointly) return Status::Ok();
  const JointFitOptions refit = RefitOptions(options);
  std::atomic<int64_t> done{0};
  progress.Update(0, kJointCount, "refining the selected types");
  parallel.Run(kJointCount, [&](int64_t i) {
    JointModel& m = fit.joints[static_cast<size_t>(i)];
    if (m.fitted && !progress.IsCancelled()) {
      m.refined = RefineJointType(observations[static_cast<size_t>(i)],
                                  m.candidates[static_cast<int>(m.type)], refit);
    }
    progress.Update(done.fetch_add(1) + 1, kJointCount, "refining the selected types");
  });
  if (progress.IsCancelled()) return CancelledError("fitting cancelled");
  return Status::Ok();
}

// Every fitted joint's selected type refitted to `bootstrap.resamples` resamples of its
// postures, one work item per (joint, resample), and summarised per axis.
Status BootstrapSelectedTypes(HandFit& fit,
                              const std::array<JointObservations, kJointCount>& observations,
                              const HandFitOptions& options, ParallelFor& parallel,
                              Progress& progress) {
  const int resamples = options.bootstrap.resamples;
  if (resamples == 0) return Status::Ok();
  // The resamples are drawn from the postures the selected type kept: its outlier test has
  // already spoken, and a resample that repeats a left-out posture would undo it.
  const JointFitOptions refit = RefitOptions(options);
  std::array<JointObservations, kJointCount> kept;
  for (const JointModel& m : fit.joints)
    if (m.fitted)
      kept[Index(m.joint)] = SelectRows(observations[Index(m.joint)], InlierRows(m.selected()));
  std::array<std::vector<JointAxes>, kJointCount> axes;
  const auto bootstrapped = [&](const JointModel& m) {
    return m.fitted &&
           static_cast<int>(kept[Index(m.joint)].rows.size()) >= options.bootstrap.min_postures;
  };
  for (JointModel& m : fit.joints)
    if (bootstrapped(m)) axes[Index(m.joint)].resize(static_cast<size_t>(resamples));
  const int64_t total = int64_t{kJointCount} * resamples;
  std::atomic<int64_t> done{0};
  progress.Update(0, total, "axis uncertainty");
  parallel.Run(total, [&](int64_t i) {
    const int j = static_cast<int>(i / resamples), r = static_cast<int>(i % resamples);
    const JointModel& m = fit.joints[j];
    if (bootstrapped(m) && !progress.IsCancelled()) {
      const JointObservations& obs = kept[j];
      const JointObservations sample =
          SelectRows(obs, ResampleRows(obs.rows.size(), options.bootstrap, m.joint, r));
      axes[j][static_cast<size_t>(r)] = FitJointType(sample, m.type, refit).axes;
    }
    const int64_t n = done.fetch_add(1) + 1;
    if (n % resamples == 0) progress.Update(n, total, "axis uncertainty");
  });
  if (progress.IsCancelled()) return CancelledError("fitting cancelled");
  for (JointModel& m : fit.joints) {
    if (!bootstrapped(m)) continue;
    JointTypeFitResult& selected = m.selected();
    selected.uncertainty = SummariseResamples(kept[Index(m.joint)], selected, axes[Index(m.joint)]);
  }
  return Status::Ok();
}

// The types of a fitted, selected joint whose cross-validation FitHand computes
// (HandFitOptions::cross_validate_every_type says which).
std::vector<JointType> TypesToCrossValidate(const JointModel& m, const HandFitOptions& o) {
  std::vector<JointType> out;
  const bool every = o.cross_validate_every_type || o.selection == Selection::kLoocv;
  bool met = false;
  for (const JointTypeFitResult& c : m.candidates) {
    if (every || !met || c.type == m.type) out.push_back(c.type);
    met = met || MeetsLimits(c.discrepancy, o.limits);
  }
  return out;
}

// The cross-validation of every (joint, type) that needs it, one work item each.
Status CrossValidateTypes(HandFit& fit,
                          const std::array<JointObservations, kJointCount>& observations,
                          const HandFitOptions& options, ParallelFor& parallel,
                          Progress& progress) {
  std::vector<std::pair<int, JointType>> items;
  for (const JointModel& m : fit.joints) {
    if (!m.fitted) continue;
    for (JointType t : TypesToCrossValidate(m, options)) items.push_back({Index(m.joint), t});
  }
  const auto total = static_cast<int64_t>(items.size());
  std::atomic<int64_t> done{0};
  progress.Update(0, total, "cross-validating");
  parallel.Run(total, [&](int64_t i) {
    const auto [j, type] = items[static_cast<size_t>(i)];
    if (!progress.IsCancelled())
      CrossValidate(observations[j], fit.joints[j].candidates[static_cast<int>(type)],
                    options.joint);
    const int64_t n = done.fetch_add(1) + 1;
    progress.Update(
        n, total,
        fmt::format("cross-validating {} {}", NameOf(static_cast<Joint>(j)), NameOf(type)));
  });
  if (progress.IsCancelled()) return CancelledError("fitting cancelled");
  return Status::Ok();
}

}  // namespace

std::vector<Coordinate> JointModel::Coordinates() const {
  std::vector<Coordinate> out;
  const JointTypeFitResult& s = selected();
  const std::vector<MotionRole>& r = roles[static_cast<int>(type)];
  for (size_t k = 0; k < r.size(); ++k) {
    Coordinate c;
    c.name = fmt::format("{}_{}", NameOf(joint), NameOf(r[k]));
    c.role = r[k];
    c.range_deg = {0, 0};  // the reference posture
    for (size_t p = 0; p < s.angles.size(); ++p) {
      const std::vector<double>& q = s.angles[p];
      // A posture the outlier test left out is not trusted to say how far the joint moves.
      if (q.empty() || (!s.inlier.empty() && !s.inlier[p])) continue;
      c.range_deg[0] = std::min(c.range_deg[0], RadToDeg(q[k]));
      c.range_deg[1] = std::max(c.range_deg[1], RadToDeg(q[k]));
    }
    out.push_back(std::move(c));
  }
  return out;
}

std::array<JointAxes, kJointCount> HandFit::SelectedAxes() const {
  std::array<JointAxes, kJointCount> axes;
  for (int j = 0; j < kJointCount; ++j) {
    if (joints[j].fitted) {
      axes[j] = joints[j].selected().axes;
    } else {
      axes[j].type = JointType::k1a;
      axes[j].axes = {JointAxis{}};
    }
  }
  return axes;
}

JointCoordinates HandFit::CoordinatesOf(const std::string& posture) const {
  JointCoordinates q;
  for (int j = 0; j < kJointCount; ++j) {
    const JointModel& m = joints[j];
    if (!m.fitted) {
      q[j] = {0.0};
      continue;
    }
    const JointTypeFitResult& s = m.selected();
    q[j].assign(InfoOf(s.type).dof, 0.0);
    for (size_t r = 0; r < s.postures.size(); ++r) {
      if (s.postures[r] == posture && !s.angles[r].empty()) q[j] = s.angles[r];
    }
  }
  return q;
}

StatusOr<HandFit> FitHand(const PoseSet& poses, const HandFitOptions& options,
                          ParallelFor& parallel, Progress& progress) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgumentError("fit-options-invalid", why);
  if (poses.size() == 0) return InvalidArgumentError("poses-empty", "no bone poses to fit");

  HandFit fit;
  fit.postures = poses.postures();
  fit.frame = EstimateHandFrame(poses);
  std::array<JointObservations, kJointCount> observations;
  for (const JointInfo& j : AllJoints()) {
    observations[Index(j.joint)] = ObserveJoint(poses, j.joint, options.weights);
    JointModel& m = fit.joints[Index(j.joint)];
    m.joint = j.joint;
    m.fitted = !options.excluded[Index(j.joint)] &&
               static_cast<int>(observations[Index(j.joint)].rows.size()) >= options.min_postures;
    if (m.fitted) {
      m.candidates.resize(kJointTypeCount);
      m.roles.resize(kJointTypeCount);
    }
  }

  // One work item per (joint, rotation model): the types that share eq. 11's solution
  // (joint_fit.h's SameRotationModel) are fitted together. Then the outlier test's rounds
  // (joint_fit.h): the joints where it leaves postures out are fitted again, every type.
  const std::vector<std::vector<JointType>> groups = RotationModelGroups();
  const auto group_count = static_cast<int64_t>(groups.size());
  std::array<std::vector<LeftOutPosture>, kJointCount> leave_out;
  std::vector<int> joints;
  for (int j = 0; j < kJointCount; ++j)
    if (fit.joints[j].fitted) joints.push_back(j);
  // The cross-validation comes after the outlier test's last round, for the types that need it.
  JointFitOptions without_loocv = options.joint;
  without_loocv.loocv = false;
  for (int round = 0; round < 3 && !joints.empty(); ++round) {
    const int64_t total = static_cast<int64_t>(joints.size()) * group_count;
    std::atomic<int64_t> done{0};
    const std::string stage = round == 0 ? "fitting joints" : "fitting joints without outliers";
    progress.Update(0, total, stage);
    parallel.Run(total, [&](int64_t i) {
      const int j = joints[static_cast<size_t>(i / group_count)];
      const std::vector<JointType>& group = groups[static_cast<size_t>(i % group_count)];
      JointModel& m = fit.joints[j];
      if (!progress.IsCancelled()) {
        for (JointTypeFitResult& r :
             FitJointTypes(observations[j], group, without_loocv, leave_out[j]))
          m.candidates[static_cast<int>(r.type)] = std::move(r);
      }
      const int64_t n = done.fetch_add(1) + 1;
      std::string types;
      for (JointType t : group) types += fmt::format("{}{}", types.empty() ? "" : "+", NameOf(t));
      progress.Update(n, total, fmt::format("{} {}", NameOf(static_cast<Joint>(j)), types));
    });
    if (progress.IsCancelled()) return CancelledError("fitting cancelled");
    if (!options.joint.outliers.enabled || round == 2) break;
    std::vector<int> again;
    for (int j : joints) {
      std::optional<std::vector<LeftOutPosture>> next =
          NextOutliers(fit.joints[j].candidates, options.joint.outliers);
      if (!next) continue;
      leave_out[j] = std::move(*next);
      again.push_back(j);
    }
    joints = std::move(again);
  }

  SelectTypes(fit, options.limits, options.pinned, options.selection);
  if (options.joint.loocv) {
    HANDKIN_RETURN_IF_ERROR(CrossValidateTypes(fit, observations, options, parallel, progress));
    SelectTypes(fit, options.limits, options.pinned, options.selection);
  }
  HANDKIN_RETURN_IF_ERROR(RefineSelectedTypes(fit, observations, options, parallel, progress));
  // Roles and signs last: the cross-validation starts from the fits as they came.
  for (JointModel& m : fit.joints) {
    if (!m.fitted) continue;
    const Eigen::Vector3d long_direction = JointLongDirection(poses, m.joint, fit.frame);
    const HandFrame frame = JointFrame(poses, m.joint, fit.frame);
    for (int t = 0; t < kJointTypeCount; ++t)
      m.roles[t] = OrientAxes(m.candidates[t], long_direction, frame);
    // The refined fit started from the candidate before it was oriented: orient it alike.
    if (m.refined)
      m.roles[static_cast<int>(m.type)] = OrientAxes(*m.refined, long_direction, frame);
  }
  HANDKIN_RETURN_IF_ERROR(BootstrapSelectedTypes(fit, observations, options, parallel, progress));
  return fit;
}

void SelectTypes(HandFit& fit, const ModelLimits& limits,
                 const std::array<std::optional<JointType>, kJointCount>& pinned,
                 Selection selection) {
  fit.limits = limits;
  fit.selection = selection;
  fit.dof = 0;
  for (JointModel& m : fit.joints) {
    m.pinned = false;
    if (!m.fitted) continue;
    Select(m, limits, pinned[Index(m.joint)], selection);
    fit.dof += InfoOf(m.type).dof;
  }
}

}  // namespace handkin
