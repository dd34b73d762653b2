#include "core/phantom/phantom.h"

#include <fmt/format.h>

#include <atomic>
#include <filesystem>
#include <fstream>

#include "core/geometry/rotation.h"
#include "core/phantom/truth_json.h"
#include "core/util/random.h"
#include "core/volume/volume.h"

namespace handkin {
namespace {

std::string PostureFile(const std::string& name, const char* what) {
  return fmt::format("{}_{}.nii.gz", name, what);
}

}  // namespace

bool PhantomOptions::IsValid(std::string* why) const {
  if (!model.IsValid(why) || !postures.IsValid(why) || !scan.IsValid(why)) return false;
  if (compression_level < 1 || compression_level > 9) {
    *why = fmt::format("compression level {} must lie in [1, 9]", compression_level);
    return false;
  }
  return true;
}

std::vector<Bone> PhantomOptions::BonesOrAll() const {
  if (!bones.empty()) return bones;
  std::vector<Bone> all;
  for (const auto& b : AllBones()) all.push_back(b.bone);
  return all;
}

namespace {

// Everything of the truth but the scans.
PhantomTruth TruthOf(const PhantomOptions& options, const HandModel& model,
                     const std::vector<Posture>& postures) {
  PhantomTruth truth;
  truth.seed = options.seed;
  truth.voxel_mm = options.scan.voxel_mm;
  truth.acquisition_voxel_mm = options.scan.acquisition_voxel_mm;
  truth.bones = options.BonesOrAll();
  for (const auto& b : AllBones()) {
    truth.centroids[Index(b.bone)] = model.bone(b.bone).centroid;
    truth.volumes_mm3[Index(b.bone)] = model.bone(b.bone).volume_mm3;
  }
  for (const auto& j : AllJoints()) truth.joints[Index(j.joint)] = model.joint(j.joint);
  for (const Posture& posture : postures) {
    TruthPosture t;
    t.name = posture.name;
    t.root = posture.root;
    t.coordinates = posture.coordinates;
    t.poses = posture.poses;
    truth.postures.push_back(std::move(t));
  }
  return truth;
}

}  // namespace

StatusOr<PhantomTruth> SimulateTruth(const PhantomOptions& options, ParallelFor& parallel) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgumentError("phantom-options-invalid", why);
  HANDKIN_ASSIGN_OR_RETURN(const HandModel model, HandModel::Build(options.model, parallel));
  return TruthOf(options, model, SamplePostures(model, options.postures, options.seed));
}

StatusOr<PhantomTruth> WritePhantom(const PhantomOptions& options, const std::string& directory,
                                    ParallelFor& parallel, Progress& progress) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgumentError("phantom-options-invalid", why);
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (ec) {
    return UnavailableError("phantom-write-failed",
                            fmt::format("cannot create {}: {}", directory, ec.message()));
  }
  const int total = options.postures.count + 2;  // model, postures..., truth
  progress.Update(0, total, "building the hand model");
  HANDKIN_ASSIGN_OR_RETURN(const HandModel model, HandModel::Build(options.model, parallel));
  const std::vector<Posture> postures = SamplePostures(model, options.postures, options.seed);
  PhantomTruth truth = TruthOf(options, model, postures);

  std::atomic<int> done{1};
  std::vector<Status> errors(postures.size());
  parallel.Run(static_cast<int64_t>(postures.size()), [&](int64_t i) {
    if (progress.IsCancelled()) {
      errors[i] = CancelledError("phantom generation cancelled");
      return;
    }
    const Posture& posture = postures[i];
    // Every pose is measured against the reference posture, so a lab segments that one with
    // care: it never has slices left out.
    ScanOptions scan_options = options.scan;
    if (i == 0) scan_options.missing_slab_probability = 0;
    const Scan scan = SimulateScan(model, posture.poses, truth.bones, scan_options,
                                   MixSeed(options.seed, 1000 + static_cast<uint64_t>(i)));
    TruthPosture& t = truth.postures[i];
    t.labels_file = PostureFile(posture.name, "labels");
    t.grid = scan.grid;
    t.voxel_counts = scan.voxel_counts;
    t.imperfections = scan.imperfections;
    NiftiWriteOptions write;
    write.compression_level = options.compression_level;
    write.description = fmt::format("handkin phantom {} labels", posture.name);
    Status s = WriteNifti<uint8_t>((std::filesystem::path(directory) / t.labels_file).string(),
                                   scan.grid, scan.labels, write);
    if (s.ok() && options.scan.image) {
      t.image_file = PostureFile(posture.name, "image");
      write.description = fmt::format("handkin phantom {} image", posture.name);
      s = WriteNifti<int16_t>((std::filesystem::path(directory) / t.image_file).string(), scan.grid,
                              scan.image, write);
    }
    errors[i] = s;
    progress.Update(done.fetch_add(1) + 1, total, posture.name);
  });
  for (const Status& s : errors) HANDKIN_RETURN_IF_ERROR(s);

  HANDKIN_RETURN_IF_ERROR(
      WritePhantomTruth(truth, (std::filesystem::path(directory) / "truth.json").string()));
  progress.Update(total, total, "done");
  return truth;
}

}  // namespace handkin
