// Volumes written in the formats labs use read back with the same grid, orientation and
// labels, for every integer and floating type.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <sstream>

#include "core/volume/volume.h"
#include "tests/support/temp_dir.h"
#include "tests/support/volumes.h"

namespace handkin {
namespace {

using testing::ObliqueGrid;
using testing::SlabLabels;
using testing::TempDir;

template <typename T>
std::vector<T> Cast(const std::vector<int64_t>& v) {
  return std::vector<T>(v.begin(), v.end());
}

void ExpectSameGrid(const Grid& got, const Grid& want, double tol_mm) {
  EXPECT_EQ(got.dims, want.dims);
  EXPECT_LT((got.index_to_scanner - want.index_to_scanner).cwiseAbs().maxCoeff(), tol_mm)
      << "got\n"
      << got.index_to_scanner << "\nwant\n"
      << want.index_to_scanner;
}

// Reads labels written with values 1..5 as MC1..PD1-ish bones of the default mapping.
void ExpectLabelsRoundTrip(const std::string& path, const Grid& grid,
                           const std::vector<int64_t>& values, double tol_mm) {
  LabelReadOptions options;
  options.require_all_bones = false;
  auto labels = ReadLabelVolume(path, options);
  ASSERT_TRUE(labels.ok()) << labels.status().ToString();
  ExpectSameGrid(labels->grid, grid, tol_mm);
  ASSERT_EQ(labels->bone_codes.size(), values.size());
  for (size_t i = 0; i < values.size(); ++i) {
    ASSERT_EQ(labels->bone_codes[i], values[i]) << "voxel " << i;  // default: code == label
  }
  EXPECT_GT(labels->voxel_counts[Index(Bone::kMC1)], 0);
  EXPECT_EQ(labels->BonesPresent().size(), 5u);
}

template <typename T>
class LabelTypes : public ::testing::Test {};
using IntegerAndFloatTypes =
    ::testing::Types<uint8_t, int8_t, uint16_t, int16_t, int32_t, float, double>;
TYPED_TEST_SUITE(LabelTypes, IntegerAndFloatTypes);

TYPED_TEST(LabelTypes, NiftiOneGzippedRoundTrips) {
  TempDir dir;
  const Grid grid = ObliqueGrid();
  const auto values = SlabLabels(grid, 5);
  const std::string path = dir.File("labels.nii.gz");
  ASSERT_TRUE(WriteNifti<TypeParam>(path, grid, Cast<TypeParam>(values)).ok());
  auto header = ReadVolumeHeader(path);
  ASSERT_TRUE(header.ok()) << header.status().ToString();
  EXPECT_EQ(header->format, VolumeFormat::kNifti1);
  EXPECT_EQ(header->orientation_source, "sform");
  // The sform is stored as float32: about 1e-5 mm at these coordinates.
  ExpectLabelsRoundTrip(path, grid, values, 1e-4);
}

TYPED_TEST(LabelTypes, NiftiTwoRoundTrips) {
  TempDir dir;
  const Grid grid = ObliqueGrid();
  const auto values = SlabLabels(grid, 5);
  const std::string path = dir.File("labels.nii");
  NiftiWriteOptions options;
  options.version = 2;
  ASSERT_TRUE(WriteNifti<TypeParam>(path, grid, Cast<TypeParam>(values), options).ok());
  EXPECT_EQ(ReadVolumeHeader(path)->format, VolumeFormat::kNifti2);
  ExpectLabelsRoundTrip(path, grid, values, 1e-9);  // NIfTI-2 stores doubles
}

TYPED_TEST(LabelTypes, NrrdRoundTripsInLpsAndRas) {
  TempDir dir;
  const Grid grid = ObliqueGrid();
  const auto values = SlabLabels(grid, 5);
  for (bool lps : {true, false}) {
    for (bool gzip : {true, false}) {
      const std::string path = dir.File(fmt::format("labels-{}-{}.nrrd", lps, gzip));
      NrrdWriteOptions options;
      options.lps = lps;
      options.gzip = gzip;
      ASSERT_TRUE(WriteNrrd<TypeParam>(path, grid, Cast<TypeParam>(values), options).ok());
      ExpectLabelsRoundTrip(path, grid, values, 1e-9);
      EXPECT_EQ(ReadVolumeHeader(path)->orientation_source,
                lps ? "space directions (left-posterior-superior)"
                    : "space directions (right-anterior-superior)");
    }
  }
}

TEST(GreyVolume, RoundTripsInEveryFormat) {
  TempDir dir;
  const Grid grid = ObliqueGrid({10, 9, 8});
  std::vector<int16_t> ints(static_cast<size_t>(grid.VoxelCount()));
  std::vector<float> floats(ints.size());
  for (size_t i = 0; i < ints.size(); ++i) {
    ints[i] = static_cast<int16_t>(static_cast<int>(i * 37 % 4000) - 500);
    floats[i] = 0.25f * static_cast<float>(ints[i]);
  }
  ASSERT_TRUE(WriteNifti<int16_t>(dir.File("g.nii.gz"), grid, ints).ok());
  ASSERT_TRUE(WriteNifti<float>(dir.File("f.nii"), grid, floats).ok());
  ASSERT_TRUE(WriteNrrd<float>(dir.File("f.nrrd"), grid, floats).ok());
  for (const char* name : {"g.nii.gz", "f.nii", "f.nrrd"}) {
    auto grey = ReadGreyVolume(dir.File(name));
    ASSERT_TRUE(grey.ok()) << name << ": " << grey.status().ToString();
    ExpectSameGrid(grey->grid, grid, 1e-4);
    const float scale = std::string(name) == "g.nii.gz" ? 1.0f : 0.25f;
    for (size_t i = 0; i < ints.size(); ++i) {
      ASSERT_EQ(grey->values[i], scale * static_cast<float>(ints[i])) << name << " voxel " << i;
    }
  }
}

TEST(NiftiOrientation, FallsBackToTheQformAndConvertsUnits) {
  TempDir dir;
  // The qform holds a rotation, spacings and an offset (no shear): an oblique grid fits.
  const Grid grid = ObliqueGrid();
  const auto values = SlabLabels(grid, 5);
  const std::string path = dir.File("q.nii");
  ASSERT_TRUE(WriteNifti<uint8_t>(path, grid, Cast<uint8_t>(values)).ok());
  testing::Patch<int16_t>(path, 254, 0);  // sform_code = 0
  auto header = ReadVolumeHeader(path);
  ASSERT_TRUE(header.ok()) << header.status().ToString();
  EXPECT_EQ(header->orientation_source, "qform");
  ExpectSameGrid(header->grid, grid, 1e-4);

  testing::Patch<uint8_t>(path, 123, 1);  // xyz_units = metres
  header = ReadVolumeHeader(path);
  ASSERT_TRUE(header.ok());
  EXPECT_NEAR(header->grid.Spacing()[0], 380.0, 1e-3);
}

TEST(LabelMapping, AnOverrideMapsOtherValuesToBones) {
  TempDir dir;
  const Grid grid = ObliqueGrid();
  auto values = SlabLabels(grid, 3);
  for (auto& v : values) v = v ? 1000 + v : 0;  // 1001, 1002, 1003
  const std::string path = dir.File("l.nii.gz");
  ASSERT_TRUE(WriteNifti<int16_t>(path, grid, Cast<int16_t>(values)).ok());
  LabelReadOptions options;
  options.mapping = *LabelMapping::Parse("PD5:1001,MC2:1002,PP3:1003");
  auto labels = ReadLabelVolume(path, options);
  ASSERT_TRUE(labels.ok()) << labels.status().ToString();
  EXPECT_EQ(labels->BonesPresent(), (std::vector<Bone>{Bone::kMC2, Bone::kPP3, Bone::kPD5}));

  // Written back with the default values and read with the default mapping: same bones.
  ASSERT_TRUE(WriteLabelVolumeNifti(dir.File("d.nii.gz"), *labels, LabelMapping::Default()).ok());
  LabelReadOptions defaults;
  defaults.require_all_bones = false;
  auto again = ReadLabelVolume(dir.File("d.nii.gz"), defaults);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->bone_codes, labels->bone_codes);
}

TEST(OtherReaders, NibabelSeesTheSameMillimetreGeometry) {
  // nibabel, the reader most labs script with, must agree on the voxel-to-scanner affine.
  TempDir dir;
  const Grid grid = ObliqueGrid();
  const std::string path = dir.File("nb.nii.gz");
  ASSERT_TRUE(WriteNifti<uint8_t>(path, grid, Cast<uint8_t>(SlabLabels(grid, 5))).ok());
  const std::string out = dir.File("affine.txt");
  const std::string cmd = "/usr/bin/python3 -c \"import nibabel as nb, numpy as np; i = nb.load('" +
                          path + "'); np.savetxt('" + out + "', i.affine); print(i.shape)\" > " +
                          dir.File("shape.txt");
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "nibabel is needed (scripts/install-deps.sh)";
  std::istringstream affine(testing::ReadFile(out));
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      double v;
      affine >> v;
      EXPECT_NEAR(v, grid.index_to_scanner(r, c), 1e-4) << r << "," << c;
    }
  }
  EXPECT_EQ(testing::ReadFile(dir.File("shape.txt")), "(24, 20, 16)\n");
}

}  // namespace
}  // namespace handkin
