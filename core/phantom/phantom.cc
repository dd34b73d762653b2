#include "core/phantom/phantom.h"

#include <fmt/format.h>

#include <algorithm>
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

// The mirror that makes the left hand: x -> 2 x0 - x, x0 the hand's placement centre.
class Mirror {
 public:
  Mirror() : offset_(2.0 * HandPlacementCentre().x(), 0.0, 0.0) {}

  Eigen::Vector3d Point(const Eigen::Vector3d& p) const { return s_ * p + offset_; }
  // M T M: the motion the mirrored bone makes.
  RigidTransform Motion(const RigidTransform& t) const {
    return {s_ * t.rotation * s_, s_ * (t.rotation * offset_ + t.translation) + offset_};
  }
  // The axis of the mirrored joint, pointing so that the same angle turns the mirrored bone
  // as the original angle turned the original (a mirror reverses the sense of rotation).
  JointAxis Axis(const JointAxis& a) const { return {-(s_ * a.direction), Point(a.point)}; }

  // The scan of the mirrored world: voxels reversed along i, on the grid whose index i runs
  // the other way (index_to_scanner' = M A F, F reversing i), determinant kept positive.
  void Scan(handkin::Scan& scan) const {
    const auto& d = scan.grid.dims;
    for (int64_t k = 0; k < d[2]; ++k) {
      for (int64_t j = 0; j < d[1]; ++j) {
        const int64_t row = scan.grid.Linear(0, j, k);
        std::reverse(scan.labels.begin() + row, scan.labels.begin() + row + d[0]);
        if (!scan.image.empty())
          std::reverse(scan.image.begin() + row, scan.image.begin() + row + d[0]);
      }
    }
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity(), f = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = s_;
    m.topRightCorner<3, 1>() = offset_;
    f(0, 0) = -1;
    f(0, 3) = static_cast<double>(d[0] - 1);
    scan.grid.index_to_scanner = m * scan.grid.index_to_scanner * f;
  }

  void Truth(PhantomTruth& t) const {
    t.left_hand = true;
    for (Eigen::Vector3d& c : t.centroids) c = Point(c);
    for (JointTruth& j : t.joints)
      for (JointAxis& a : j.axes.axes) a = Axis(a);
    for (TruthPosture& p : t.postures) {
      p.root = Motion(p.root);
      for (RigidTransform& pose : p.poses) pose = Motion(pose);
    }
  }

 private:
  Eigen::Matrix3d s_ = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  Eigen::Vector3d offset_;
};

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
  if (options.left_hand) Mirror().Truth(truth);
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
    Scan scan = SimulateScan(model, posture.poses, truth.bones, scan_options,
                             MixSeed(options.seed, 1000 + static_cast<uint64_t>(i)));
    if (options.left_hand) Mirror().Scan(scan);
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
