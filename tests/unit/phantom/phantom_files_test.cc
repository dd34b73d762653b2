// The phantom's files as a lab would receive them: NIfTI label maps and images that read
// back with the truth's grids, every bone present, and poses that carry the reference
// posture's bones onto each posture's segmentation.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "core/phantom/phantom.h"
#include "core/phantom/truth_json.h"
#include "core/util/thread_pool.h"
#include "core/volume/volume.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

using testing::TempDir;

PhantomOptions SmallPhantom(int postures, double voxel) {
  PhantomOptions o;
  o.seed = 5;
  o.postures.count = postures;
  o.scan.voxel_mm = Eigen::Vector3d::Constant(voxel);
  o.scan.acquisition_voxel_mm = Eigen::Vector3d::Constant(2 * voxel);
  o.model.sdf_spacing_mm = 0.66 * voxel;
  return o;
}

class PhantomFiles : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    ThreadPool pool(2);
    auto truth = WritePhantom(SmallPhantom(3, 0.5), dir_->path().string(), pool, NoProgress());
    ASSERT_TRUE(truth.ok()) << truth.status().ToString();
    truth_ = new PhantomTruth(std::move(*truth));
  }
  static void TearDownTestSuite() {
    delete truth_;
    delete dir_;
  }
  static std::string PathOf(const std::string& file) { return (dir_->path() / file).string(); }
  static LabelVolume Labels(const TruthPosture& p) {
    auto labels = ReadLabelVolume(PathOf(p.labels_file));  // default mapping, all 19 bones
    EXPECT_TRUE(labels.ok()) << labels.status().ToString();
    return std::move(*labels);
  }

  static TempDir* dir_;
  static PhantomTruth* truth_;
};
TempDir* PhantomFiles::dir_ = nullptr;
PhantomTruth* PhantomFiles::truth_ = nullptr;

TEST_F(PhantomFiles, TruthFileRoundTrips) {
  auto read = ReadPhantomTruth(PathOf("truth.json"));
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  ASSERT_EQ(read->postures.size(), 4u);
  EXPECT_EQ(read->postures[0].name, "p00");
  for (size_t p = 0; p < read->postures.size(); ++p) {
    for (int b = 0; b < kBoneCount; ++b) {
      const RigidTransform& x = read->postures[p].poses[b];
      const RigidTransform& y = truth_->postures[p].poses[b];
      EXPECT_LT((x.rotation - y.rotation).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_LT((x.translation - y.translation).norm(), 1e-9);
    }
    EXPECT_EQ(read->postures[p].coordinates[Index(Joint::kMCP2)].size(), 2u);
  }
  EXPECT_EQ(read->joints[Index(Joint::kCMC1)].axes.type, JointType::k2ona);
}

TEST_F(PhantomFiles, VolumesReadBackOnTheTruthsGridsWithEveryBone) {
  for (const TruthPosture& p : truth_->postures) {
    const LabelVolume labels = Labels(p);
    EXPECT_LT(labels.grid.CornerDistance(p.grid), 1e-3) << p.name;
    EXPECT_EQ(ReadVolumeHeader(PathOf(p.labels_file))->orientation_source, "sform");
    auto image = ReadGreyVolume(PathOf(p.image_file));
    ASSERT_TRUE(image.ok()) << image.status().ToString();
    EXPECT_TRUE(CheckSameGrid(labels.grid, image->grid).ok()) << p.name;
    for (const auto& b : AllBones()) {
      const int64_t n = labels.voxel_counts[Index(b.bone)];
      EXPECT_EQ(n, p.voxel_counts[Index(b.bone)]) << p.name << " " << b.name;
      // The segmentation follows the cancellous bone inside the cortex: well below the whole
      // bone's volume, and well above nothing.
      const double mm3 = n * labels.grid.VoxelVolume();
      const double whole = truth_->volumes_mm3[Index(b.bone)];
      EXPECT_GT(mm3, 0.25 * whole) << p.name << " " << b.name;
      EXPECT_LT(mm3, 0.95 * whole) << p.name << " " << b.name;
    }
  }
}

TEST_F(PhantomFiles, EachPostureHasItsOwnFieldOfView) {
  const auto& ps = truth_->postures;
  for (size_t a = 0; a < ps.size(); ++a) {
    for (size_t b = a + 1; b < ps.size(); ++b) {
      const bool same_dims = ps[a].grid.dims == ps[b].grid.dims;
      const double origin_shift = (ps[a].grid.Origin() - ps[b].grid.Origin()).norm();
      EXPECT_TRUE(!same_dims || origin_shift > 1.0) << ps[a].name << " vs " << ps[b].name;
    }
  }
}

// The fraction of bone b's reference voxels that `motion` carries onto b's voxels in the
// posture's label map.
double Overlap(const LabelVolume& ref, const LabelVolume& posture, Bone b,
               const RigidTransform& motion) {
  const uint8_t code = LabelVolume::CodeOf(b);
  int64_t total = 0, hit = 0;
  for (int64_t k = 0; k < ref.grid.dims[2]; ++k) {
    for (int64_t j = 0; j < ref.grid.dims[1]; ++j) {
      for (int64_t i = 0; i < ref.grid.dims[0]; ++i) {
        if (ref.bone_codes[ref.grid.Linear(i, j, k)] != code) continue;
        ++total;
        const Eigen::Vector3d x = motion * ref.grid.IndexToScanner(Eigen::Vector3d(i, j, k));
        const Eigen::Vector3d u = posture.grid.ScannerToIndex(x);
        const int64_t pi = std::lround(u.x()), pj = std::lround(u.y()), pk = std::lround(u.z());
        if (posture.grid.Contains(pi, pj, pk) &&
            posture.bone_codes[posture.grid.Linear(pi, pj, pk)] == code)
          ++hit;
      }
    }
  }
  return total ? static_cast<double>(hit) / total : 0.0;
}

TEST_F(PhantomFiles, TruePosesCarryReferenceBonesOntoEachPosturesSegmentation) {
  const LabelVolume ref = Labels(truth_->postures[0]);
  double sum = 0;
  int count = 0;
  for (size_t p = 1; p < truth_->postures.size(); ++p) {
    const TruthPosture& tp = truth_->postures[p];
    const LabelVolume posture = Labels(tp);
    for (const auto& b : AllBones()) {
      const RigidTransform& motion = tp.poses[Index(b.bone)];
      const double truth = Overlap(ref, posture, b.bone, motion);
      // Boundary jitter, threshold offsets and the odd missing slab cost a few voxels.
      EXPECT_GT(truth, 0.6) << tp.name << " " << b.name;
      sum += truth;
      ++count;
      // A wrong pose does far worse: the test can tell.
      const double moved = motion.CentroidDisplacement(truth_->centroids[Index(b.bone)]).norm();
      if (moved > 4.0) {
        EXPECT_LT(Overlap(ref, posture, b.bone, RigidTransform::Identity()), truth - 0.3)
            << tp.name << " " << b.name;
      }
    }
  }
  EXPECT_GT(sum / count, 0.8);
}

TEST_F(PhantomFiles, MarrowIsBrightAndTheCortexAroundItDark) {
  const TruthPosture& p = truth_->postures[1];
  const LabelVolume labels = Labels(p);
  const GreyVolume image = *ReadGreyVolume(PathOf(p.image_file));
  double inside = 0, rim = 0, air = 0;
  int64_t n_inside = 0, n_rim = 0, n_air = 0;
  const auto& d = labels.grid.dims;
  for (int64_t k = 1; k + 1 < d[2]; ++k) {
    for (int64_t j = 1; j + 1 < d[1]; ++j) {
      for (int64_t i = 1; i + 1 < d[0]; ++i) {
        const int64_t v = labels.grid.Linear(i, j, k);
        if (labels.bone_codes[v]) {
          inside += image.values[v];
          ++n_inside;
          continue;
        }
        bool next_to_bone = false;
        for (int64_t s : {int64_t{1}, d[0], d[0] * d[1]}) {
          next_to_bone |= labels.bone_codes[v - s] != 0 || labels.bone_codes[v + s] != 0;
        }
        if (next_to_bone) {
          rim += image.values[v];
          ++n_rim;
        } else if (i < 3 && j < 3) {
          air += image.values[v];
          ++n_air;
        }
      }
    }
  }
  inside /= n_inside;
  rim /= n_rim;
  air /= n_air;
  EXPECT_GT(inside, 1.6 * rim) << "marrow " << inside << " rim " << rim;
  EXPECT_GT(rim, air) << "partial volume and soft tissue outside the cortex";
  EXPECT_LT(air, 0.1 * inside);
}

TEST_F(PhantomFiles, NibabelReadsTheSameMillimetreGeometry) {
  const TruthPosture& p = truth_->postures[2];
  const std::string out = PathOf("affine.txt");
  const std::string cmd = "/usr/bin/python3 -c \"import nibabel as nb, numpy as np; np.savetxt('" +
                          out + "', nb.load('" + PathOf(p.image_file) + "').affine)\"";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::istringstream affine(testing::ReadFile(out));
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      double v;
      affine >> v;
      EXPECT_NEAR(v, p.grid.index_to_scanner(r, c), 1e-4);
    }
  }
}

TEST(PhantomDeterminism, TheSameSeedGivesTheSameFiles) {
  TempDir a, b, c;
  ThreadPool pool(2);
  PhantomOptions o = SmallPhantom(1, 1.0);
  ASSERT_TRUE(WritePhantom(o, a.path().string(), pool, NoProgress()).ok());
  ASSERT_TRUE(WritePhantom(o, b.path().string(), pool, NoProgress()).ok());
  o.seed = 6;
  ASSERT_TRUE(WritePhantom(o, c.path().string(), pool, NoProgress()).ok());
  for (const char* f : {"p01_labels.nii.gz", "p01_image.nii.gz", "truth.json"}) {
    EXPECT_EQ(testing::ReadFile(a.File(f)), testing::ReadFile(b.File(f))) << f;
    EXPECT_NE(testing::ReadFile(a.File(f)), testing::ReadFile(c.File(f))) << f;
  }
}

TEST(PhantomCommand, WritesAPhantomAndRefusesBadOptions) {
  TempDir dir;
  auto r =
      testing::RunHandkin("phantom --quiet --out " + dir.File("h") +
                          " --postures 1 --voxel 1.0 --bones MC2,PP2,PM2 --joint-type MCP2=3ona");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto truth = ReadPhantomTruth(dir.File("h/truth.json"));
  ASSERT_TRUE(truth.ok());
  EXPECT_FALSE(truth->left_hand);
  EXPECT_EQ(truth->bones.size(), 3u);
  EXPECT_EQ(truth->joints[Index(Joint::kMCP2)].axes.type, JointType::k3ona);
  auto labels = ReadLabelVolume(dir.File("h/p01_labels.nii.gz"));
  ASSERT_FALSE(labels.ok());  // only three bones were segmented
  EXPECT_EQ(labels.status().reason(), "labels-missing");

  // --left: the mirror image, said so in the truth; the same voxels in reverse order along i.
  r = testing::RunHandkin("phantom --quiet --left --out " + dir.File("l") +
                          " --postures 1 --voxel 1.0 --bones MC2,PP2,PM2 --joint-type MCP2=3ona");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto left = ReadPhantomTruth(dir.File("l/truth.json"));
  ASSERT_TRUE(left.ok());
  EXPECT_TRUE(left->left_hand);
  const double x0 = HandPlacementCentre().x();
  EXPECT_NEAR(left->centroids[Index(Bone::kPP2)].x() - x0,
              -(truth->centroids[Index(Bone::kPP2)].x() - x0), 1e-9);
  LabelReadOptions any;
  any.require_all_bones = false;
  const LabelVolume right_map = *ReadLabelVolume(dir.File("h/p01_labels.nii.gz"), any);
  const LabelVolume left_map = *ReadLabelVolume(dir.File("l/p01_labels.nii.gz"), any);
  ASSERT_EQ(left_map.grid.dims, right_map.grid.dims);
  const auto& d = right_map.grid.dims;
  int64_t mismatched = 0, bone = 0;
  for (int64_t k = 0; k < d[2]; ++k)
    for (int64_t j = 0; j < d[1]; ++j)
      for (int64_t i = 0; i < d[0]; ++i) {
        const uint8_t code = right_map.bone_codes[right_map.grid.Linear(i, j, k)];
        mismatched += left_map.bone_codes[left_map.grid.Linear(d[0] - 1 - i, j, k)] != code;
        bone += code != 0;
      }
  EXPECT_EQ(mismatched, 0);
  EXPECT_GT(bone, 1000);
  EXPECT_GT(left_map.grid.Directions().determinant(), 0);

  for (const std::string bad :
       {"--joint-type MCP2=4x", "--bones XX9", "--voxel 0", "--postures 0"}) {
    r = testing::RunHandkin("phantom --quiet --out " + dir.File("bad") + " " + bad);
    EXPECT_EQ(r.exit_code, 1) << bad;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << bad << ": " << r.err;
  }
}

}  // namespace
}  // namespace handkin
