// `handkin fit POSES.json...`: every joint fitted with every joint type, one type selected per
// joint at the requested accuracy, printed as a table or as docs/design.md's model JSON.
#include <fmt/format.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/fitting/chain_fit.h"
#include "core/fitting/hand_fit.h"
#include "core/geometry/rotation.h"
#include "core/io/model_json.h"
#include "core/io/pose_set_json.h"
#include "core/phantom/phantom.h"
#include "core/phantom/truth_json.h"
#include "core/phantom/truth_poses.h"
#include "core/util/thread_pool.h"
#include "server/cli/cli_util.h"
#include "server/cli/commands.h"
#include "server/cli/console_progress.h"
#include "server/cli/truth_report.h"

namespace handkin::cli {
namespace {

struct FitArgs {
  std::vector<std::string> poses;
  std::string preset;
  std::string selection = "limits";
  double rot_limit = 0, trans_limit = 0;
  std::vector<std::string> pins;
  bool no_loocv = false, loocv_every_type = false, no_chains = false, unweighted = false,
       keep_outliers = false, two_stage = false;
  std::string truth;  // a phantom's truth.json to compare the model with
  std::string out;    // where to write the model JSON
  double noise_deg = 0, noise_mm = 0;
  uint64_t noise_seed = 1;
  int threads = 0;
  int bootstrap = 200;
  bool json = false, quiet = false;
};

StatusOr<HandFitOptions> OptionsOf(const FitArgs& a) {
  const bool limits = a.rot_limit > 0 || a.trans_limit > 0;
  if (limits && !a.preset.empty()) {
    return InvalidArgumentError("fit-options-invalid",
                                "give either --preset or --rot-limit/--trans-limit");
  }
  if (limits && !(a.rot_limit > 0 && a.trans_limit > 0)) {
    return InvalidArgumentError("fit-options-invalid", "--rot-limit and --trans-limit go together");
  }
  HANDKIN_ASSIGN_OR_RETURN(HandFitOptions o,
                           HandFitOptions::Preset(a.preset.empty() ? "intermediate" : a.preset));
  if (limits) o.limits = {a.rot_limit, a.trans_limit};
  for (const std::string& pin : a.pins) {
    const size_t eq = pin.find('=');
    const auto joint = JointFromName(pin.substr(0, eq));
    const auto type =
        eq == std::string::npos ? std::nullopt : JointTypeFromName(pin.substr(eq + 1));
    if (!joint || !type) {
      return InvalidArgumentError(
          "pin-invalid", fmt::format("--pin '{}': expected JOINT=TYPE such as MCP3=2oia", pin));
    }
    o.pinned[Index(*joint)] = *type;
  }
  o.joint.loocv = !a.no_loocv;
  o.cross_validate_every_type = a.loocv_every_type;
  o.joint.outliers.enabled = !a.keep_outliers;
  if (a.two_stage) o.refine_selected = false;
  const auto rule = SelectionFromName(a.selection);
  if (!rule) {
    return InvalidArgumentError("fit-options-invalid", "--selection must be limits, loocv or bic");
  }
  o.selection = *rule;
  o.bootstrap.resamples = a.bootstrap;
  o.weights.use_weights = !a.unweighted;
  std::string why;
  if (!o.IsValid(&why)) return InvalidArgumentError("fit-options-invalid", why);
  return o;
}

// A phantom's truth.json is recognised by its joints and postures; its true poses are used,
// with the simulated registration error of --noise-deg / --noise-mm.
bool IsPhantomTruth(const nlohmann::json& j) {
  return j.is_object() && j.contains("joints") && j.contains("postures") && !j.contains("poses");
}

StatusOr<PoseSet> ReadPoses(const FitArgs& a) {
  PoseSet poses;
  for (const std::string& path : a.poses) {
    std::ifstream f(path);
    if (!f) return NotFoundError("poses-unreadable", fmt::format("cannot open {}", path));
    const nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
    if (j.is_discarded())
      return InvalidArgumentError("poses-invalid", fmt::format("{} is not JSON", path));
    if (IsPhantomTruth(j)) {
      if (a.poses.size() != 1) {
        return InvalidArgumentError("poses-invalid",
                                    "a phantom's truth.json is fitted on its own, not merged");
      }
      auto truth = PhantomTruthFromJson(j);
      if (!truth.ok()) return truth.status().WithContext(path);
      return NoisyTruthPoses(*truth, DegToRad(a.noise_deg), a.noise_mm, a.noise_seed);
    }
    HANDKIN_RETURN_IF_ERROR(AddPoseSetJson(j, &poses).WithContext(path));
  }
  return poses;
}

void PrintTable(const HandFit& fit, const std::vector<FingerChainFit>& chains) {
  fmt::print("limits: {:.1f} deg, {:.1f} mm; {} DoF\n", fit.limits.rot_deg, fit.limits.trans_mm,
             fit.dof);
  fmt::print("{:<6} {:<5} {:>3} {:>9} {:>9} {:>9} {:>9}  {}\n", "joint", "type", "dof", "rot_deg",
             "trans_mm", "cv_rot", "cv_trans", "ranges (deg); axes known to (95 %)");
  for (const JointModel& m : fit.joints) {
    if (!m.fitted) {
      fmt::print("{:<6} not fitted (too few postures)\n", NameOf(m.joint));
      continue;
    }
    const JointTypeFitResult& s = m.selected();
    std::string ranges;
    for (const Coordinate& c : m.Coordinates()) {
      ranges += fmt::format("{}{} [{:.0f}, {:.0f}]", ranges.empty() ? "" : ", ", NameOf(c.role),
                            c.range_deg[0], c.range_deg[1]);
    }
    for (const AxisUncertainty& u : s.uncertainty)
      ranges += fmt::format("; {:.1f} deg / {:.1f} mm", u.direction_deg_95, u.position_mm_95);
    fmt::print("{:<6} {:<5} {:>3} {:>9.2f} {:>9.2f} {:>9} {:>9}  {}{}{}\n", NameOf(m.joint),
               NameOf(m.type), InfoOf(m.type).dof, s.discrepancy.rot_mean_deg,
               s.discrepancy.trans_mean_mm,
               s.loocv ? fmt::format("{:.2f}", s.loocv->rot_mean_deg) : "-",
               s.loocv ? fmt::format("{:.2f}", s.loocv->trans_mean_mm) : "-", ranges,
               m.pinned ? "  (pinned)" : "", m.meets_limits ? "" : "  (over the limits)");
    if (!m.indistinguishable_from.empty()) {
      std::string types;
      for (JointType t : m.indistinguishable_from)
        types += fmt::format("{}{} ({} DoF)", types.empty() ? "" : ", ", NameOf(t), InfoOf(t).dof);
      fmt::print("{:<6}   not distinguishable from {}\n", "", types);
    }
    for (const LeftOutPosture& p : s.left_out)
      fmt::print("{:<6}   left out {}: {}\n", "", p.posture, p.reason);
  }
  for (const FingerChainFit& c : chains) {
    fmt::print("finger {} chain: {} postures, residual {:.2f} deg, {:.2f} mm per bone\n", c.finger,
               c.postures.size(), c.rot_mean_deg, c.trans_mean_mm);
  }
}

int RunFit(const FitArgs& a) {
  auto options = OptionsOf(a);
  if (!options.ok()) return ReportError(options.status());
  if (!(a.noise_deg >= 0 && a.noise_mm >= 0)) {
    return ReportError(InvalidArgumentError("fit-options-invalid",
                                            "--noise-deg and --noise-mm must be non-negative"));
  }
  StatusOr<PhantomTruth> truth = PhantomTruth{};
  if (!a.truth.empty()) {
    if (a.json) {
      return ReportError(InvalidArgumentError(
          "fit-options-invalid", "--truth prints a table: use --out FILE for the model JSON"));
    }
    truth = ReadPhantomTruth(a.truth);
    if (!truth.ok()) return ReportError(truth.status());
  }
  auto poses = ReadPoses(a);
  if (!poses.ok()) return ReportError(poses.status());
  ThreadPool pool(a.threads);
  ConsoleProgress progress("fit", a.quiet);
  auto fit = FitHand(*poses, *options, pool, progress);
  progress.Finish();
  if (!fit.ok()) return ReportError(fit.status());
  std::vector<FingerChainFit> chains;
  if (!a.no_chains) chains = FitFingerChains(*fit, *poses, {}, pool);
  ModelOptions o;
  o.chains = a.no_chains ? nullptr : &chains;
  const Model model = ModelOf(*fit, *poses, o);
  const nlohmann::json document = ModelJson(model);
  if (!a.out.empty()) {
    std::ofstream f(a.out);
    f << document.dump(1) << '\n';
    if (!f) {
      return ReportError(
          UnavailableError("model-write-failed", fmt::format("cannot write {}", a.out)));
    }
  }
  if (a.json) {
    fmt::print("{}\n", document.dump(1));
  } else {
    PrintTable(*fit, chains);
  }
  if (!a.truth.empty()) {
    fmt::print("against the truth:\n");
    PrintModelAgainstTruth(model, *truth);
  }
  return 0;
}

}  // namespace

void RegisterFitCommand(CLI::App& app) {
  auto a = std::make_shared<FitArgs>();
  CLI::App* cmd = app.add_subcommand(
      "fit", "Fit joint axes and select joint types from bone poses (pose JSON); prints the model");
  cmd->add_option("POSES", a->poses,
                  "pose JSON files ({\"poses\": [...]}, as handkin register --json prints), or one "
                  "phantom truth.json")
      ->required();
  cmd->add_option(
      "--preset", a->preset,
      "simple (9 deg, 6 mm), intermediate (6 deg, 3 mm; default), complex (3 deg, 2 mm), mocap "
      "(Section II-F's joint set for motion capture)");
  cmd->add_option("--rot-limit", a->rot_limit,
                  "rotational limit on a joint's weighted-mean discrepancy (deg)");
  cmd->add_option("--trans-limit", a->trans_limit, "translational limit (mm)");
  // One value per --pin, so that the pose files after it stay positional.
  cmd->add_option("--pin", a->pins, "fix a joint's type, e.g. --pin MCP3=2oia (repeatable)")
      ->allow_extra_args(false);
  cmd->add_flag("--no-loocv", a->no_loocv, "skip the leave-one-out cross-validation");
  cmd->add_flag("--loocv-every-type", a->loocv_every_type,
                "cross-validate every type (by default only the types up to the first that "
                "meets the limits, and the selected one)");
  cmd->add_option("--selection", a->selection,
                  "how each joint's type is chosen: limits (the paper's, default), loocv (the "
                  "limits on the cross-validated discrepancies) or bic (no limits; needs the "
                  "poses' sigmas)");
  cmd->add_flag("--keep-outliers", a->keep_outliers,
                "fit every posture: no posture is left out for a residual far above the "
                "joint's median");
  cmd->add_flag("--two-stage", a->two_stage,
                "the paper's fit only (eq. 11, then eq. 13): the selected types are not refined "
                "on rotations and translations together (the mocap preset's default)");
  cmd->add_flag("--no-chains", a->no_chains, "skip the whole-finger chain fits");
  cmd->add_option("--bootstrap", a->bootstrap,
                  "resamples of the postures for every axis's 95 % cone and radius (0: none)")
      ->capture_default_str();
  cmd->add_flag("--unweighted", a->unweighted,
                "weigh every posture the same (ignore sigma_r, sigma_t)");
  cmd->add_option("--noise-deg", a->noise_deg,
                  "truth.json input: RMS rotation error added to every pose (deg)");
  cmd->add_option("--noise-mm", a->noise_mm,
                  "truth.json input: RMS centroid error added to every pose (mm)");
  cmd->add_option("--noise-seed", a->noise_seed, "truth.json input: seed of the added error");
  cmd->add_option("--threads", a->threads, "worker threads (default: all cores)");
  cmd->add_flag("--json", a->json, "print docs/design.md's model JSON");
  cmd->add_option("--out", a->out, "also write the model JSON to this file");
  cmd->add_option("--truth", a->truth,
                  "a phantom's truth.json: print the model against it (types, axis errors)");
  cmd->add_flag("--quiet", a->quiet, "no progress line");
  cmd->callback([a] { ExitCode() = RunFit(*a); });
}

}  // namespace handkin::cli
