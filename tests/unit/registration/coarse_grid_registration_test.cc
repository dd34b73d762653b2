// Registration where real data is hardest (issue 13): label maps at the acquisition grid
// (0.76 mm), anisotropic voxels (0.4 x 0.4 x 0.8 mm), a small little finger and a thin
// segmentation. On each, every segmented bone gets an answer, no pose off by more than 5
// degrees goes unflagged, and the accuracy holds to a looser version of the benchmark's
// targets (tests/bench/registration_bench prints the figures per bone class and grid).
#include <gtest/gtest.h>

#include <algorithm>

#include "core/geometry/rotation.h"
#include "core/phantom/phantom.h"
#include "core/registration/registration.h"
#include "core/util/statistics.h"
#include "core/util/thread_pool.h"
#include "core/volume/volume.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

constexpr int kPostures = 4;

struct Outcome {
  PhantomTruth truth;
  std::vector<BonePoseEstimate> poses;
  std::vector<double> rot_deg;  // of the poses that have one
  int flagged = 0;

  double Median() const { return Percentile(rot_deg, 0.5); }
  double P90() const { return Percentile(rot_deg, 0.9); }
  void Print(const char* grid) const {
    std::printf("%s: median %.3f deg, p90 %.3f deg, %d of %zu flagged\n", grid, Median(), P90(),
                flagged, poses.size());
  }
};

Outcome RegisterPhantom(PhantomOptions p) {
  testing::TempDir dir;
  ThreadPool pool(2);
  p.postures.count = kPostures;
  p.model.sdf_spacing_mm = std::clamp(0.66 * p.scan.voxel_mm.minCoeff(), 0.15, 1.0);
  auto truth = WritePhantom(p, dir.path().string(), pool, NoProgress());
  if (!truth.ok()) throw std::runtime_error(truth.status().ToString());
  Outcome out{std::move(*truth), {}, {}, 0};
  RegistrationOptions o;
  auto points = [&](const TruthPosture& tp) {
    auto read = ReadLabelVolume((dir.path() / tp.labels_file).string());
    if (!read.ok()) throw std::runtime_error(read.status().ToString());
    const LabelVolume labels = std::move(*read);
    const GreyVolume image = *ReadGreyVolume((dir.path() / tp.image_file).string());
    return *ExtractBonePoints(labels, &image, {}, {}, pool);
  };
  std::vector<ReferenceBone> reference;
  for (BonePoints& b : points(out.truth.postures[0]))
    reference.push_back(PrepareReferenceBone(std::move(b), o));
  for (int i = 1; i <= kPostures; ++i) {
    const TruthPosture& tp = out.truth.postures[i];
    for (auto& e : RegisterPosture(reference, points(tp), tp.name, o, pool)) {
      if (e.status != PoseStatus::kDiscarded) {
        out.rot_deg.push_back(
            RadToDeg(AngDist(e.motion.rotation, tp.poses[Index(e.bone)].rotation)));
      }
      out.flagged += e.status == PoseStatus::kFlagged;
      out.poses.push_back(std::move(e));
    }
  }
  return out;
}

const TruthPosture& PostureOf(const Outcome& o, const std::string& name) {
  for (const auto& p : o.truth.postures)
    if (p.name == name) return p;
  throw std::logic_error("no such posture");
}

// Every bone of every posture is answered; one of 300 voxels or more has a pose; a pose off by
// more than 5 degrees says so; every pose says which path produced it.
void CheckEveryBoneIsAnsweredAndGrossErrorsFlagged(const Outcome& o) {
  EXPECT_EQ(o.poses.size(), static_cast<size_t>(kBoneCount * kPostures));
  for (const auto& e : o.poses) {
    const TruthPosture& tp = PostureOf(o, e.posture);
    const int64_t voxels =
        std::min(tp.voxel_counts[Index(e.bone)], o.truth.postures[0].voxel_counts[Index(e.bone)]);
    if (voxels >= 300) {
      EXPECT_NE(e.status, PoseStatus::kDiscarded) << e.posture << " " << NameOf(e.bone);
    }
    EXPECT_NE(e.path, e.status == PoseStatus::kDiscarded ? "clusters" : "none");
    if (e.status == PoseStatus::kDiscarded) continue;
    const double err = RadToDeg(AngDist(e.motion.rotation, tp.poses[Index(e.bone)].rotation));
    if (err > 5.0) {
      EXPECT_EQ(e.status, PoseStatus::kFlagged)
          << e.posture << " " << NameOf(e.bone) << " off by " << err << " deg";
      EXPECT_GT(e.review_priority, 0);
    }
  }
}

// A phantom scanned and segmented at (0.76 mm)^3, the paper's acquisition grid.
PhantomOptions AtTheAcquisitionGrid(uint64_t seed) {
  PhantomOptions p;
  p.seed = seed;
  p.scan.voxel_mm.setConstant(0.76);
  p.scan.acquisition_voxel_mm.setConstant(0.76);
  return p;
}

TEST(CoarseGridRegistration, AtTheAcquisitionGrid) {
  PhantomOptions p = AtTheAcquisitionGrid(31);
  const Outcome o = RegisterPhantom(p);
  CheckEveryBoneIsAnsweredAndGrossErrorsFlagged(o);
  o.Print("0.76 mm");
  // The benchmark's targets are 0.5 / 2.5 deg; four postures are a small sample.
  EXPECT_LE(o.Median(), 0.5);
  EXPECT_LE(o.P90(), 3.5);
  EXPECT_LE(o.flagged, static_cast<int>(0.25 * o.poses.size()));
}

TEST(CoarseGridRegistration, OnAnisotropicVoxels) {
  PhantomOptions p;
  p.seed = 32;
  p.scan.voxel_mm = Eigen::Vector3d(0.4, 0.4, 0.8);
  p.scan.acquisition_voxel_mm.setConstant(0.8);
  const Outcome o = RegisterPhantom(p);
  EXPECT_TRUE(o.truth.postures[1].grid.Spacing().isApprox(Eigen::Vector3d(0.4, 0.4, 0.8), 1e-9));
  CheckEveryBoneIsAnsweredAndGrossErrorsFlagged(o);
  o.Print("0.4 x 0.4 x 0.8 mm");
  EXPECT_LE(o.Median(), 0.5);
  EXPECT_LE(o.P90(), 3.5);
  EXPECT_LE(o.flagged, static_cast<int>(0.3 * o.poses.size()));
}

// A little finger whose last two phalanges are 0.8 times the size (the distal one 10-50 voxels
// at 0.76 mm) and a segmenter who draws 0.1 mm inside the bone: the small bones still get an
// answer, and a wrong one says so.
TEST(CoarseGridRegistration, WithASmallLittleFingerAndAThinSegmentation) {
  PhantomOptions p = AtTheAcquisitionGrid(33);
  p.scan.segmentation_offset_mm = -0.1;
  for (Bone b : {Bone::kPM5, Bone::kPD5}) p.model.bone_scale[Index(b)] = 0.8;
  const Outcome o = RegisterPhantom(p);
  CheckEveryBoneIsAnsweredAndGrossErrorsFlagged(o);
  o.Print("0.76 mm, PM5 and PD5 x 0.8, thin");
  EXPECT_LE(o.Median(), 0.6);
  int pd5 = 0;
  for (const auto& e : o.poses) pd5 += e.bone == Bone::kPD5 && e.status != PoseStatus::kDiscarded;
  EXPECT_EQ(pd5, kPostures) << "PD5 has a pose in every posture";
}

// A small hand (every bone 0.7 times the size: a child's, or a small adult's) at the
// acquisition grid: distal phalanges of a few hundred voxels, where clustering often finds
// no mode or only one too small to be a pose. Every bone still gets an answer (a fallback,
// flagged, where clustering could not decide), and a wrong one says so.
TEST(CoarseGridRegistration, OfASmallHand) {
  PhantomOptions p = AtTheAcquisitionGrid(34);
  p.model.bone_scale.fill(0.7);
  const Outcome o = RegisterPhantom(p);
  CheckEveryBoneIsAnsweredAndGrossErrorsFlagged(o);
  o.Print("0.76 mm, a hand 0.7 times the size");
  EXPECT_LE(o.Median(), 1.0);
}

// A left hand (the phantom mirrored, its scans' index-to-scanner matrices with a positive
// determinant as a scanner writes them) registers as the right one does.
TEST(CoarseGridRegistration, OfALeftHand) {
  PhantomOptions p = AtTheAcquisitionGrid(31);
  p.left_hand = true;
  const Outcome o = RegisterPhantom(p);
  for (const TruthPosture& t : o.truth.postures)
    EXPECT_GT(t.grid.Directions().determinant(), 0) << t.name;
  EXPECT_LT(o.truth.centroids[Index(Bone::kMC1)].x(), o.truth.centroids[Index(Bone::kMC3)].x())
      << "the thumb on the other side (the right hand's is at larger x)";
  CheckEveryBoneIsAnsweredAndGrossErrorsFlagged(o);
  o.Print("0.76 mm, left hand");
  EXPECT_LE(o.Median(), 0.5);
  EXPECT_LE(o.P90(), 3.5);
  EXPECT_LE(o.flagged, static_cast<int>(0.25 * o.poses.size()));
}

}  // namespace
}  // namespace handkin
