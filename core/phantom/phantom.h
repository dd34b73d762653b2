// The built-in phantom hand: the demo's data, the tests' and the benchmarks'.
//
// WritePhantom builds the ground-truth model (HandModel), samples the postures
// (SamplePostures), simulates each posture's scan (SimulateScan) and writes, into one
// directory,
//   pNN_labels.nii.gz   the label map (docs/design.md's default label values), uint8
//   pNN_image.nii.gz    the grey-value image on the same grid, int16
//   truth.json          every bone's pose per posture, every joint's axes and angles
// p00 is the reference posture. The same options and seed give the same files.
//
// A left hand (PhantomOptions::left_hand) is the right hand's world mirrored in the plane
// x = HandPlacementCentre().x: meshes, poses, axes and scans alike. Its joint coordinates are
// the right hand's (flexion stays positive: each axis turns with the mirror), and its volumes
// are the right hand's voxels in reverse order along i with the mirrored grid, so that their
// index-to-scanner matrices keep a positive determinant, as a scanner writes them.
#pragma once

#include <string>
#include <vector>

#include "core/phantom/hand_model.h"
#include "core/phantom/posture_sampler.h"
#include "core/phantom/scan_simulator.h"
#include "core/util/parallel.h"
#include "core/util/progress.h"
#include "core/util/status.h"

namespace handkin {

struct PhantomOptions {
  uint64_t seed = 1;
  std::vector<Bone> bones;  // the bones to segment; empty: all 19
  HandModelOptions model;
  PostureSamplerOptions postures;  // postures.count: besides the reference posture
  ScanOptions scan;
  int compression_level = 1;  // gzip level of the .nii.gz files (1: fastest)
  bool left_hand = false;     // the right hand mirrored (see above)

  bool IsValid(std::string* why) const;
  std::vector<Bone> BonesOrAll() const;
};

struct TruthPosture {
  std::string name;
  std::string labels_file;  // relative to the phantom's directory
  std::string image_file;   // empty when no image was simulated
  Grid grid;
  RigidTransform root;
  JointCoordinates coordinates;                  // radians
  std::array<RigidTransform, kBoneCount> poses;  // reference -> this posture
  std::array<int64_t, kBoneCount> voxel_counts{};
  std::vector<std::string> imperfections;
};

// What truth.json holds (its codec: core/phantom/truth_json.h).
struct PhantomTruth {
  uint64_t seed = 0;
  bool left_hand = false;
  Eigen::Vector3d voxel_mm = Eigen::Vector3d::Zero();  // segmentation grid, per slab axis
  Eigen::Vector3d acquisition_voxel_mm = Eigen::Vector3d::Zero();
  std::vector<Bone> bones;
  std::array<Eigen::Vector3d, kBoneCount> centroids;  // solid centroids, reference posture
  std::array<double, kBoneCount> volumes_mm3{};
  std::array<JointTruth, kJointCount> joints;
  std::vector<TruthPosture> postures;  // postures[0] is the reference posture
};

StatusOr<PhantomTruth> WritePhantom(const PhantomOptions& options, const std::string& directory,
                                    ParallelFor& parallel, Progress& progress);

// The truth WritePhantom would write, without simulating or writing any scan (grids and file
// names stay empty): the model's joints and the sampled postures' poses, for fitting.
StatusOr<PhantomTruth> SimulateTruth(const PhantomOptions& options, ParallelFor& parallel);

}  // namespace handkin
