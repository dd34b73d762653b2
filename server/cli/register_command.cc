// `handkin register REF_LABELS POSTURE_LABELS`: every bone's motion from the reference posture
// to the posture, as docs/design.md's pose JSON. Either side may instead be a point-set file
// (`--ref-points`, `--points`: what the service stores after an ingest, and what it hands to
// Slurm array tasks), and `--out` writes the pose JSON to a file atomically. With no posture
// labels but `--image`, the bones are registered straight into the posture's grey image
// (image_registration.h: only the reference posture segmented), and `--propagated` writes the
// reference's label map carried onto the posture by the poses.
#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/geometry/rotation.h"
#include "core/io/pose_json.h"
#include "core/registration/image_registration.h"
#include "core/registration/registration.h"
#include "core/util/files.h"
#include "core/util/thread_pool.h"
#include "core/volume/volume.h"
#include "server/cli/cli_util.h"
#include "server/cli/commands.h"
#include "server/cli/console_progress.h"
#include "server/store/point_store.h"

namespace handkin::cli {
namespace {

struct RegisterArgs {
  std::string ref_labels, posture_labels, ref_image, image, bones, posture;
  std::string ref_points, points, out, propagated;
  LabelArgs labels;
  int repeats = 100;
  uint64_t seed = 1;
  bool no_refine = false;
  int threads = 0;
  bool json = false;
  bool quiet = false;
};

// "p07_labels.nii.gz" -> "p07".
std::string PostureNameOf(const std::string& path) {
  std::string name = std::filesystem::path(path).filename().string();
  for (const char* ext : {".seg.nrrd", ".nii.gz", ".nii", ".nrrd", ".nhdr"}) {
    const std::string e = ext;
    if (name.size() > e.size() && name.compare(name.size() - e.size(), e.size(), e) == 0) {
      name.resize(name.size() - e.size());
      break;
    }
  }
  for (const char* suffix : {"_labels", "-labels", "_seg", "_mask"}) {
    const std::string s = suffix;
    if (name.size() > s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0)
      name.resize(name.size() - s.size());
  }
  return name;
}

// A point-set file's bones (only `bones` when not empty).
StatusOr<std::vector<BonePoints>> ReadPointSetsOf(const std::string& path,
                                                  const std::vector<Bone>& bones) {
  HANDKIN_ASSIGN_OR_RETURN(std::vector<BonePoints> all, ReadPointSets(path));
  if (bones.empty()) return all;
  std::vector<BonePoints> some;
  for (BonePoints& b : all)
    if (std::find(bones.begin(), bones.end(), b.bone) != bones.end()) some.push_back(std::move(b));
  return some;
}

// Prints the poses as a table, or writes them as pose JSON (to stdout with --json).
int ReportPoses(const RegisterArgs& a, const std::vector<BonePoseEstimate>& poses) {
  if (a.json || !a.out.empty()) {
    nlohmann::json out = {{"poses", nlohmann::json::array()}};
    for (const auto& e : poses) out["poses"].push_back(PoseEstimateJson(e));
    if (a.out.empty()) {
      fmt::print("{}\n", out.dump(2));
      return 0;
    }
    const Status written = WriteFileAtomically(a.out, out.dump(2) + "\n");
    return written.ok() ? 0 : ReportError(written);
  }
  fmt::print("{:<4} {:<9} {:>9} {:>9} {:>7} {:>7} {:>8}  {}\n", "bone", "status", "rot_deg",
             "trans_mm", "sr_deg", "st_mm", "cluster", "flags");
  for (const auto& e : poses) {
    std::string flags;
    for (const auto& f : e.flags) flags += (flags.empty() ? "" : ",") + f;
    fmt::print("{:<4} {:<9} {:>9.2f} {:>9.2f} {:>7.2f} {:>7.3f} {:>4}/{:<3}  {}\n", NameOf(e.bone),
               NameOf(e.status), RadToDeg(RotationAngle(e.motion.rotation)),
               e.motion.CentroidDisplacement(e.centroid).norm(), RadToDeg(e.sigma_r), e.sigma_t,
               e.chosen_cluster >= 0 ? e.clusters[e.chosen_cluster].size : 0, e.repeats, flags);
  }
  return 0;
}

// Only the reference posture segmented: the bones found in the posture's grey image.
int RunRegisterIntoImage(const RegisterArgs& a, const RegistrationOptions& registration,
                         const LabelReadOptions& read) {
  if (a.ref_labels.empty() || a.ref_image.empty()) {
    return ReportError(InvalidArgumentError(
        "register-inputs-invalid",
        "registering into an unsegmented image needs REF_LABELS and --ref-image"));
  }
  if (!a.bones.empty()) {
    // The bones are found along the hand's tree, each from its parent: all of them.
    return ReportError(InvalidArgumentError(
        "register-inputs-invalid", "--bones cannot be used when registering into an image"));
  }
  const ImageRegistrationOptions options = ImageRegistrationOptions::From(registration);
  auto labels = ReadLabelVolume(a.ref_labels, read);
  if (!labels.ok()) return ReportError(labels.status().WithContext(a.ref_labels));
  auto ref_image = ReadGreyVolume(a.ref_image, read.limits);
  if (!ref_image.ok()) return ReportError(ref_image.status().WithContext(a.ref_image));
  auto image = ReadGreyVolume(a.image, read.limits);
  if (!image.ok()) return ReportError(image.status().WithContext(a.image));
  ThreadPool pool(a.threads);
  auto reference = PrepareImageReference(std::move(*labels), *ref_image, options, pool);
  if (!reference.ok()) return ReportError(reference.status().WithContext(a.ref_labels));
  const std::string name = !a.posture.empty() ? a.posture : PostureNameOf(a.image);
  ConsoleProgress progress("register", a.quiet);
  auto results = RegisterIntoImages(*reference, {{name, &*image}}, options, pool, progress);
  progress.Finish();
  if (!results.ok()) return ReportError(results.status());
  ImagePostureResult& r = (*results)[0];
  if (!a.propagated.empty()) {
    const Status written =
        WriteLabelVolumeNifti(a.propagated, r.propagated, reference->labels.mapping);
    if (!written.ok()) return ReportError(written.WithContext(a.propagated));
  }
  return ReportPoses(a, r.poses);
}

int RunRegister(const RegisterArgs& a) {
  RegistrationOptions options;
  options.repeats = a.repeats;
  options.seed = a.seed;
  options.refine = !a.no_refine;
  std::string why;
  if (!options.IsValid(&why))
    return ReportError(InvalidArgumentError("registration-options-invalid", why));
  auto bones = ParseBoneList(a.bones);
  if (!bones.ok()) return ReportError(bones.status());
  const auto read = LabelReadOptionsFrom(a.labels);
  if (!read.ok()) return ReportError(read.status());
  if (a.posture_labels.empty() && a.points.empty() && !a.image.empty())
    return RunRegisterIntoImage(a, options, *read);
  if (!a.propagated.empty()) {
    return ReportError(InvalidArgumentError(
        "register-inputs-invalid", "--propagated needs a posture given by its image alone"));
  }
  if (a.ref_labels.empty() == a.ref_points.empty() ||
      a.posture_labels.empty() == a.points.empty()) {
    return ReportError(InvalidArgumentError(
        "register-inputs-invalid",
        "give the reference as REF_LABELS or --ref-points, and the posture as POSTURE_LABELS, "
        "--points or (unsegmented) --image alone (one of each)"));
  }
  ThreadPool pool(a.threads);
  auto ref = a.ref_points.empty() ? ReadBonePoints(a.ref_labels, a.ref_image, *read, *bones, pool)
                                  : ReadPointSetsOf(a.ref_points, *bones);
  if (!ref.ok()) return ReportError(ref.status());
  auto posture = a.points.empty() ? ReadBonePoints(a.posture_labels, a.image, *read, *bones, pool)
                                  : ReadPointSetsOf(a.points, *bones);
  if (!posture.ok()) return ReportError(posture.status());
  std::vector<ReferenceBone> reference;
  for (BonePoints& b : *ref) reference.push_back(PrepareReferenceBone(std::move(b), options));

  const std::string name = !a.posture.empty()
                               ? a.posture
                               : PostureNameOf(a.points.empty() ? a.posture_labels : a.points);
  ConsoleProgress progress("register", a.quiet);
  const auto poses = RegisterPosture(reference, *posture, name, options, pool, progress);
  progress.Finish();
  return ReportPoses(a, poses);
}

}  // namespace

void RegisterRegisterCommand(CLI::App& app) {
  auto a = std::make_shared<RegisterArgs>();
  CLI::App* cmd = app.add_subcommand(
      "register",
      "Estimate every bone's motion from the reference posture to a posture (pose JSON)");
  cmd->add_option("REF_LABELS", a->ref_labels, "the reference posture's label map");
  cmd->add_option("POSTURE_LABELS", a->posture_labels, "the posture's label map");
  cmd->add_option("--ref-points", a->ref_points,
                  "the reference's bone points (a .pts file of the service) instead of REF_LABELS");
  cmd->add_option("--points", a->points,
                  "the posture's bone points (a .pts file) instead of POSTURE_LABELS");
  cmd->add_option("--out", a->out,
                  "write the pose JSON to this file (a temporary file renamed: all or nothing)");
  cmd->add_option("--ref-image", a->ref_image, "the reference posture's grey image (same grid)");
  cmd->add_option("--image", a->image,
                  "the posture's grey image (same grid); alone, without POSTURE_LABELS: the "
                  "bones are found in it (only the reference segmented; needs --ref-image)");
  cmd->add_option("--propagated", a->propagated,
                  "with --image alone: write the reference's labels carried onto the posture "
                  "(NIfTI)");
  cmd->add_option("--bones", a->bones, "only these bones, e.g. MC2,PP2");
  AddLabelOptions(cmd, &a->labels);
  cmd->add_option("--posture", a->posture,
                  "the posture's name in the output (default: from the file name)");
  cmd->add_option("--repeats", a->repeats, "estimates per bone (paper: 100)")
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "random seed; the same seed gives the same poses")
      ->capture_default_str();
  cmd->add_flag("--no-refine", a->no_refine, "skip the ICP refinement after clustering");
  cmd->add_option("--threads", a->threads, "worker threads (default: all cores)");
  cmd->add_flag("--json", a->json, "print the poses as docs/design.md's pose JSON");
  cmd->add_flag("--quiet", a->quiet, "no progress line");
  cmd->callback([a] { ExitCode() = RunRegister(*a); });
}

}  // namespace handkin::cli
