// Every kind of bad volume gets its own reason and a message a person can act on.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>

#include "core/volume/volume.h"
#include "tests/support/temp_dir.h"
#include "tests/support/volumes.h"

namespace handkin {
namespace {

using testing::ObliqueGrid;
using testing::Patch;
using testing::SlabLabels;
using testing::TempDir;

// NIfTI-1 header offsets.
constexpr size_t kDim = 40, kDatatype = 70, kPixdim = 76, kQformCode = 252, kSformCode = 254;

class VolumeValidation : public ::testing::Test {
 protected:
  // A valid, uncompressed NIfTI-1 label map with bones 1..5, for patching.
  std::string ValidNifti(const std::string& name = "v.nii") {
    const std::string path = dir_.File(name);
    const auto v = SlabLabels(grid_, 5);
    std::vector<uint8_t> bytes(v.begin(), v.end());
    EXPECT_TRUE(WriteNifti<uint8_t>(path, grid_, bytes).ok());
    return path;
  }
  std::string Nrrd(const std::string& name, const std::string& header, size_t data_bytes) {
    const std::string path = dir_.File(name);
    testing::WriteFile(path, header + "\n" + std::string(data_bytes, '\1'));
    return path;
  }
  static LabelReadOptions Lenient() {
    LabelReadOptions o;
    o.require_all_bones = false;
    return o;
  }
  void ExpectReason(const std::string& path, const std::string& reason,
                    const LabelReadOptions& options = Lenient()) {
    auto got = ReadLabelVolume(path, options);
    ASSERT_FALSE(got.ok()) << path << " was accepted";
    EXPECT_EQ(got.status().reason(), reason) << got.status().ToString();
    EXPECT_NE(got.status().message().find(path), std::string::npos)
        << "the message names the file: " << got.status().message();
  }

  TempDir dir_;
  Grid grid_ = ObliqueGrid();
};

TEST_F(VolumeValidation, MissingAndEmptyFiles) {
  ExpectReason(dir_.File("nope.nii"), "volume-unreadable");
  testing::WriteFile(dir_.File("empty.nii"), "");
  ExpectReason(dir_.File("empty.nii"), "volume-truncated");
}

TEST_F(VolumeValidation, WrongMagic) {
  testing::WriteFile(dir_.File("png.nii"),
                     std::string("\x89PNG\r\n\x1a\n", 8) + std::string(600, 'x'));
  ExpectReason(dir_.File("png.nii"), "volume-wrong-magic");
  // An Analyze 7.5 header: right size, no NIfTI magic, no orientation.
  const std::string analyze = ValidNifti("analyze.nii");
  testing::PatchBytes(analyze, 344, "\0\0\0\0", 4);
  ExpectReason(analyze, "volume-wrong-magic");
}

TEST_F(VolumeValidation, TruncatedFiles) {
  const std::string nii = ValidNifti("t.nii");
  std::filesystem::resize_file(nii, std::filesystem::file_size(nii) - 100);
  ExpectReason(nii, "volume-truncated");

  const std::string header_only = ValidNifti("h.nii");
  std::filesystem::resize_file(header_only, 200);
  ExpectReason(header_only, "volume-truncated");

  const std::string gz = dir_.File("t.nii.gz");
  const auto v = SlabLabels(grid_, 5);
  ASSERT_TRUE(WriteNifti<uint8_t>(gz, grid_, std::vector<uint8_t>(v.begin(), v.end())).ok());
  std::filesystem::resize_file(gz, std::filesystem::file_size(gz) / 2);
  ExpectReason(gz, "volume-truncated");

  ExpectReason(Nrrd("t.nrrd",
                    "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\n"
                    "space: left-posterior-superior\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n"
                    "space origin: (0,0,0)\nencoding: raw\n",
                    40),
               "volume-truncated");
}

TEST_F(VolumeValidation, NotThreeDimensional) {
  const std::string two_d = ValidNifti("2d.nii");
  Patch<int16_t>(two_d, kDim, 2);
  ExpectReason(two_d, "volume-not-3d");

  const std::string four_d = ValidNifti("4d.nii");
  Patch<int16_t>(four_d, kDim, 4);
  Patch<int16_t>(four_d, kDim + 8, 12);  // dim[4] = 12 time points
  ExpectReason(four_d, "volume-not-3d");

  ExpectReason(Nrrd("2d.nrrd",
                    "NRRD0004\ntype: uint8\ndimension: 2\nsizes: 4 4\n"
                    "space dimension: 2\nspace directions: (1,0) (0,1)\nencoding: raw\n",
                    16),
               "volume-not-3d");
}

TEST_F(VolumeValidation, AbsurdDimensionsAreRefusedBeforeAllocating) {
  const std::string huge = ValidNifti("huge.nii");
  for (int a = 1; a <= 3; ++a) Patch<int16_t>(huge, kDim + 2 * a, 32000);
  const auto start = std::chrono::steady_clock::now();
  ExpectReason(huge, "volume-too-large");
  // 32000^3 bytes would take minutes to even touch; refusing takes no time.
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2));

  LabelReadOptions tight = Lenient();
  tight.limits.max_voxels = 1000;
  ExpectReason(ValidNifti("small.nii"), "volume-too-large", tight);

  ExpectReason(Nrrd("huge.nrrd",
                    "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 100000 100000 100000\n"
                    "space: left-posterior-superior\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n"
                    "space origin: (0,0,0)\nencoding: raw\n",
                    10),
               "volume-too-large");

  const std::string zero = ValidNifti("zero.nii");
  Patch<int16_t>(zero, kDim + 4, 0);
  ExpectReason(zero, "volume-header-invalid");
}

TEST_F(VolumeValidation, ZeroOrNonFiniteSpacing) {
  const std::string zero = ValidNifti("zs.nii");
  Patch<float>(zero, kPixdim + 4, 0.0f);
  ExpectReason(zero, "volume-spacing-invalid");
  const std::string nan = ValidNifti("ns.nii");
  Patch<float>(nan, kPixdim + 8, std::nanf(""));
  ExpectReason(nan, "volume-spacing-invalid");
  ExpectReason(Nrrd("zs.nrrd",
                    "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\n"
                    "space: left-posterior-superior\nspace directions: (0,0,0) (0,1,0) (0,0,1)\n"
                    "space origin: (0,0,0)\nencoding: raw\n",
                    8),
               "volume-spacing-invalid");
}

TEST_F(VolumeValidation, NoUsableOrientation) {
  const std::string none = ValidNifti("none.nii");
  Patch<int16_t>(none, kQformCode, 0);
  Patch<int16_t>(none, kSformCode, 0);
  ExpectReason(none, "volume-orientation-missing");
  ExpectReason(Nrrd("spacings.nrrd",
                    "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nspacings: 1 1 1\n"
                    "encoding: raw\n",
                    8),
               "volume-orientation-missing");
}

TEST_F(VolumeValidation, VoxelTypesThatAreNotScalars) {
  const std::string rgb = ValidNifti("rgb.nii");
  Patch<int16_t>(rgb, kDatatype, 128);  // DT_RGB24
  ExpectReason(rgb, "volume-type-unsupported");
}

TEST_F(VolumeValidation, NonIntegerLabelMaps) {
  std::vector<float> v(static_cast<size_t>(grid_.VoxelCount()), 0.0f);
  v[100] = 2.5f;
  ASSERT_TRUE(WriteNifti<float>(dir_.File("frac.nii.gz"), grid_, v).ok());
  ExpectReason(dir_.File("frac.nii.gz"), "labels-not-integer");
}

TEST_F(VolumeValidation, UnknownAndMissingLabels) {
  auto values = SlabLabels(grid_, 5);
  values[500] = 42;
  std::vector<uint8_t> bytes(values.begin(), values.end());
  ASSERT_TRUE(WriteNifti<uint8_t>(dir_.File("u.nii.gz"), grid_, bytes).ok());
  ExpectReason(dir_.File("u.nii.gz"), "labels-unknown");

  LabelReadOptions allow = Lenient();
  allow.allow_unknown_labels = true;
  auto read = ReadLabelVolume(dir_.File("u.nii.gz"), allow);
  ASSERT_TRUE(read.ok());
  ASSERT_EQ(read->unknown_labels.size(), 1u);
  EXPECT_EQ(read->unknown_labels[0], (std::pair<int64_t, int64_t>{42, 1}));

  // The default mapping names 19 bones; only 5 are present.
  LabelReadOptions strict;
  auto missing = ReadLabelVolume(ValidNifti("m.nii"), strict);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().reason(), "labels-missing");
  EXPECT_NE(missing.status().message().find("PD5 (label 19)"), std::string::npos);
}

TEST_F(VolumeValidation, ImageOnAnotherGrid) {
  EXPECT_TRUE(CheckSameGrid(grid_, grid_).ok());
  Grid shifted = grid_;
  shifted.index_to_scanner(0, 3) += 1.0;
  EXPECT_EQ(CheckSameGrid(grid_, shifted).reason(), "image-grid-mismatch");
  Grid nudged = grid_;
  nudged.index_to_scanner(0, 3) += 1e-4;  // float rounding of a header
  EXPECT_TRUE(CheckSameGrid(grid_, nudged).ok());
  Grid smaller = ObliqueGrid({24, 20, 15});
  EXPECT_EQ(CheckSameGrid(grid_, smaller).reason(), "image-grid-mismatch");
}

TEST_F(VolumeValidation, DetachedNrrdDataCanBeRefused) {
  testing::WriteFile(dir_.File("data.raw"), std::string(8, '\1'));
  const std::string path = Nrrd("detached.nhdr",
                                "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\n"
                                "space: left-posterior-superior\n"
                                "space directions: (1,0,0) (0,1,0) (0,0,1)\n"
                                "space origin: (0,0,0)\n"
                                "encoding: raw\ndata file: data.raw\n",
                                0);
  EXPECT_TRUE(ReadLabelVolume(path, Lenient()).ok());
  LabelReadOptions uploads = Lenient();
  uploads.limits.allow_detached_data = false;
  ExpectReason(path, "volume-detached-data", uploads);
}

TEST_F(VolumeValidation, NonFiniteGreyValues) {
  // (libnifti2 itself replaces NaN with 0 when it reads; NRRD keeps them.)
  std::vector<float> v(static_cast<size_t>(grid_.VoxelCount()), 1.0f);
  v[7] = std::nanf("");
  ASSERT_TRUE(WriteNrrd<float>(dir_.File("nan.nrrd"), grid_, v).ok());
  auto grey = ReadGreyVolume(dir_.File("nan.nrrd"));
  ASSERT_FALSE(grey.ok());
  EXPECT_EQ(grey.status().reason(), "image-values-invalid");
}

}  // namespace
}  // namespace handkin
