// `handkin phantom`: writes the built-in phantom hand (label maps, images, truth, and the
// motion capture of the same postures).
#include <fmt/format.h>

#include <chrono>
#include <filesystem>
#include <fstream>

#include "core/mocap/phantom_markers.h"
#include "core/phantom/phantom.h"
#include "core/phantom/truth_json.h"
#include "core/util/thread_pool.h"
#include "server/cli/cli_util.h"
#include "server/cli/commands.h"
#include "server/cli/console_progress.h"

namespace handkin::cli {
namespace {

struct PhantomArgs {
  std::string out;
  int postures = 50;
  std::string voxel = "0.38";
  std::string acq_voxel;  // empty: twice the voxel
  std::vector<std::string> bone_scales;
  double segmentation_offset_mm = 0;
  uint64_t seed = 1;
  std::string bones;
  std::vector<std::string> joint_types;
  bool no_image = false;
  bool left_hand = false;
  bool truth_only = false;
  int compression = 1;
  int threads = 0;
  bool quiet = false;
  double skin_artefact_mm = PhantomMarkerOptions{}.skin_artefact_mm;
  double marker_noise_mm = PhantomMarkerOptions{}.noise_mm;
  bool no_mocap = false;
};

// The phantom's motion capture: mocap.trc beside the scans, frame 1 the reference posture and
// frame k + 1 posture k, markers named as MarkerSet::Default() expects.
Status WriteMocap(const PhantomTruth& truth, const PhantomArgs& a) {
  if (a.no_mocap) return Status::Ok();
  PhantomMarkerOptions o;
  o.skin_artefact_mm = a.skin_artefact_mm;
  o.noise_mm = a.marker_noise_mm;
  o.seed = a.seed;
  HANDKIN_ASSIGN_OR_RETURN(const MarkerTrajectories markers, SimulatePhantomMarkers(truth, o));
  const std::string path = (std::filesystem::path(a.out) / "mocap.trc").string();
  std::ofstream f(path);
  f << WriteTrc(markers, "mocap.trc");
  if (!f) return UnavailableError("phantom-write-failed", fmt::format("cannot write {}", path));
  return Status::Ok();
}

// "0.76" (isotropic) or "0.4,0.4,0.8" (along the slab's x, y, z).
StatusOr<Eigen::Vector3d> ParseVoxel(const std::string& text, const char* option) {
  std::vector<double> v;
  size_t pos = 0;
  while (pos <= text.size() && v.size() < 4) {
    const size_t comma = std::min(text.find(',', pos), text.size());
    const std::string item = text.substr(pos, comma - pos);
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size()) break;
    v.push_back(x);
    pos = comma + 1;
  }
  if (pos <= text.size() || (v.size() != 1 && v.size() != 3)) {
    return InvalidArgumentError(
        "phantom-options-invalid",
        fmt::format("{} '{}' must be one size or three, e.g. 0.76 or 0.4,0.4,0.8", option, text));
  }
  if (v.size() == 1) return Eigen::Vector3d(Eigen::Vector3d::Constant(v[0]));
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

// "BONE=SCALE" items, e.g. PD5=0.7.
Status ParseBoneScales(const std::vector<std::string>& items, HandModelOptions& model) {
  for (const std::string& item : items) {
    const size_t eq = item.find('=');
    const auto bone = BoneFromName(item.substr(0, eq));
    char* end = nullptr;
    const std::string value = eq == std::string::npos ? "" : item.substr(eq + 1);
    const double scale = std::strtod(value.c_str(), &end);
    if (!bone || value.empty() || end != value.c_str() + value.size()) {
      return InvalidArgumentError(
          "phantom-options-invalid",
          fmt::format("--bone-scale '{}' must be BONE=SCALE, e.g. PD5=0.7", item));
    }
    model.bone_scale[Index(*bone)] = scale;
  }
  return Status::Ok();
}

StatusOr<PhantomOptions> OptionsFrom(const PhantomArgs& a) {
  PhantomOptions o;
  o.seed = a.seed;
  o.postures.count = a.postures;
  HANDKIN_ASSIGN_OR_RETURN(o.scan.voxel_mm, ParseVoxel(a.voxel, "--voxel"));
  if (a.acq_voxel.empty()) {
    o.scan.acquisition_voxel_mm = 2 * o.scan.voxel_mm;
  } else {
    HANDKIN_ASSIGN_OR_RETURN(o.scan.acquisition_voxel_mm, ParseVoxel(a.acq_voxel, "--acq-voxel"));
  }
  o.scan.segmentation_offset_mm = a.segmentation_offset_mm;
  o.scan.image = !a.no_image;
  o.compression_level = a.compression;
  o.left_hand = a.left_hand;
  // Distance fields finer than the voxels are wasted, coarser ones show.
  o.model.sdf_spacing_mm = std::clamp(o.scan.voxel_mm.minCoeff() * 0.66, 0.15, 1.0);
  HANDKIN_RETURN_IF_ERROR(ParseBoneScales(a.bone_scales, o.model));
  HANDKIN_ASSIGN_OR_RETURN(o.bones, ParseBoneList(a.bones));
  for (const std::string& item : a.joint_types) {
    const size_t eq = item.find('=');
    const auto joint = JointFromName(item.substr(0, eq));
    const auto type =
        eq == std::string::npos ? std::nullopt : JointTypeFromName(item.substr(eq + 1));
    if (!joint || !type) {
      return InvalidArgumentError(
          "phantom-options-invalid",
          fmt::format("--joint-type '{}' must be JOINT=TYPE, e.g. MCP3=3oia (types 1a 2cia 2oia "
                      "2ia 2ona 2na 3oia 3ona)",
                      item));
    }
    o.model.types[Index(*joint)] = *type;
  }
  std::string why;
  if (!o.IsValid(&why)) return InvalidArgumentError("phantom-options-invalid", why);
  return o;
}

// The truth alone (joints, postures, poses), no scans: input for `handkin fit` in seconds.
int RunTruthOnly(const PhantomOptions& options, const PhantomArgs& args, ThreadPool& pool) {
  auto truth = SimulateTruth(options, pool);
  if (!truth.ok()) return ReportError(truth.status());
  std::error_code ec;
  std::filesystem::create_directories(args.out, ec);
  if (ec) {
    return ReportError(UnavailableError(
        "phantom-write-failed", fmt::format("cannot create {}: {}", args.out, ec.message())));
  }
  const std::string path = (std::filesystem::path(args.out) / "truth.json").string();
  if (Status s = WritePhantomTruth(*truth, path); !s.ok()) return ReportError(s);
  if (Status s = WriteMocap(*truth, args); !s.ok()) return ReportError(s);
  if (!args.quiet) {
    fmt::print("wrote the truth of {} postures of {} bones (no scans) to {}\n",
               truth->postures.size(), truth->bones.size(), path);
  }
  return 0;
}

int RunPhantom(const PhantomArgs& args) {
  auto options = OptionsFrom(args);
  if (!options.ok()) return ReportError(options.status());
  ThreadPool pool(args.threads);
  if (args.truth_only) return RunTruthOnly(*options, args, pool);
  ConsoleProgress progress("phantom", args.quiet);
  const auto start = std::chrono::steady_clock::now();
  auto truth = WritePhantom(*options, args.out, pool, progress);
  progress.Finish();
  if (!truth.ok()) return ReportError(truth.status());
  if (Status s = WriteMocap(*truth, args); !s.ok()) return ReportError(s);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const TruthPosture& ref = truth->postures.front();
  if (!args.quiet) {
    fmt::print(
        "wrote {} postures ({} + reference p00) of {} bones to {} in {:.1f} s on {} threads\n",
        truth->postures.size(), truth->postures.size() - 1, truth->bones.size(), args.out, seconds,
        pool.concurrency());
    fmt::print("  reference label map: {}\n  truth: {}/truth.json\n", ref.grid.Describe(),
               args.out);
    if (!args.no_mocap) {
      fmt::print("  motion capture: {}/mocap.trc (3 markers per segment, skin artefact {} mm)\n",
                 args.out, args.skin_artefact_mm);
    }
  }
  return 0;
}

}  // namespace

void RegisterPhantomCommand(CLI::App& app) {
  auto args = std::make_shared<PhantomArgs>();
  CLI::App* cmd = app.add_subcommand(
      "phantom",
      "Write the built-in phantom hand: label maps, MRI-like images, the truth, motion capture");
  cmd->add_option("--out", args->out, "output directory")->required();
  cmd->add_option("--postures", args->postures, "postures besides the reference posture")
      ->capture_default_str();
  cmd->add_option("--voxel", args->voxel,
                  "segmentation voxel size (mm): one size or three, e.g. 0.4,0.4,0.8")
      ->capture_default_str();
  cmd->add_option("--acq-voxel", args->acq_voxel,
                  "acquisition voxel size (mm) the image is formed at, one or three sizes "
                  "(default: twice --voxel)");
  cmd->add_option("--bone-scale", args->bone_scales,
                  "make a bone smaller or larger, e.g. --bone-scale PD5=0.7 (repeatable)")
      ->allow_extra_args(false);
  cmd->add_option("--segmentation-offset-mm", args->segmentation_offset_mm,
                  "grow (positive) or shrink (negative) every label: a thick or thin segmenter")
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "random seed; the same seed gives the same files")
      ->capture_default_str();
  cmd->add_option("--bones", args->bones, "only these bones, e.g. MC2,PP2,PM2 (default: all 19)");
  cmd->add_option("--joint-type", args->joint_types,
                  "give a joint another type, e.g. --joint-type MCP3=3oia (repeatable)")
      ->allow_extra_args(false);
  cmd->add_flag("--no-image", args->no_image, "write label maps only");
  cmd->add_flag("--left", args->left_hand, "a left hand (the right one mirrored)");
  cmd->add_flag("--truth-only", args->truth_only,
                "write truth.json only (joints, postures, bone poses), no scans; for handkin fit");
  cmd->add_option("--compression", args->compression, "gzip level 1-9")->capture_default_str();
  cmd->add_option("--threads", args->threads, "worker threads (default: all cores)");
  cmd->add_flag("--quiet", args->quiet, "no progress or summary");
  cmd->add_option("--skin-artefact-mm", args->skin_artefact_mm,
                  "mocap.trc: how far markers slide over their bones at 90 deg of flexion")
      ->capture_default_str();
  cmd->add_option("--marker-noise-mm", args->marker_noise_mm, "mocap.trc: camera noise (RMS)")
      ->capture_default_str();
  cmd->add_flag("--no-mocap", args->no_mocap, "do not write mocap.trc");
  cmd->callback([args] { ExitCode() = RunPhantom(*args); });
}

}  // namespace handkin::cli
