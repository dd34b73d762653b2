// Volumes from clients that nobody trusts: a header may lie about its size, name another
// file, or promise more than memory holds. Each is refused from its header, before any data
// file is opened or any voxel allocated, with a reason of its own.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <filesystem>

#include "core/util/utf8.h"
#include "core/volume/volume.h"
#include "tests/support/temp_dir.h"
#include "tests/support/volumes.h"

namespace handkin {
namespace {

using testing::ObliqueGrid;
using testing::Patch;
using testing::TempDir;

constexpr size_t kDim = 40, kPixdim = 76, kVoxOffset = 108;

const char kNrrdSpace[] =
    "space: left-posterior-superior\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n"
    "space origin: (0,0,0)\n";

std::string Gzip(const std::string& bytes) {
  uLongf size = compressBound(static_cast<uLong>(bytes.size())) + 64;
  std::string out(size, '\0');
  z_stream z{};
  deflateInit2(&z, 9, Z_DEFLATED, 15 + 16, 9, Z_DEFAULT_STRATEGY);
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
  z.avail_in = static_cast<uInt>(bytes.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  deflate(&z, Z_FINISH);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

class HostileVolumes : public ::testing::Test {
 protected:
  static LabelReadOptions Uploads(int64_t max_mb = 4096) {
    LabelReadOptions o;
    o.require_all_bones = false;
    o.limits = VolumeLimits::ForUploads(max_mb << 20);
    return o;
  }
  // The reason a label map, the same file as an image, and its bytes in memory are refused for.
  void ExpectRefused(const std::string& path, const std::string& reason,
                     const LabelReadOptions& options = Uploads()) {
    auto labels = ReadLabelVolume(path, options);
    ASSERT_FALSE(labels.ok()) << path << " was accepted as labels";
    EXPECT_EQ(labels.status().reason(), reason) << labels.status().ToString();
    EXPECT_TRUE(IsValidUtf8(labels.status().message()));
    auto image = ReadGreyVolume(path, options.limits);
    ASSERT_FALSE(image.ok()) << path << " was accepted as an image";
    EXPECT_EQ(image.status().reason(), reason) << image.status().ToString();
    auto header = ReadVolumeHeader(path, options.limits);
    ASSERT_FALSE(header.ok());
    EXPECT_EQ(header.status().reason(), reason) << header.status().ToString();
  }
  std::string Write(const std::string& name, const std::string& bytes) {
    testing::WriteFile(dir_.File(name), bytes);
    return dir_.File(name);
  }
  std::string ValidNifti(const std::string& name, const Grid& grid) {
    std::vector<uint8_t> v(static_cast<size_t>(grid.VoxelCount()), 1);
    EXPECT_TRUE(WriteNifti<uint8_t>(dir_.File(name), grid, v).ok());
    return dir_.File(name);
  }
  TempDir dir_;
};

TEST_F(HostileVolumes, NrrdNamingADataFileIsRefusedWhateverItsSpelling) {
  // The secret must never appear in an answer: a reader that opened it would echo it.
  const std::string secret = Write("secret.raw", std::string(8, '\x2a'));
  for (const std::string& line :
       {"data file: " + secret, "Data File: " + secret, "DATA FILE: " + secret,
        "datafile: " + secret, "data file: LIST\n" + secret, "Data  File : " + secret}) {
    SCOPED_TRACE(line);
    const std::string path =
        Write("d.nhdr", std::string("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\n") +
                            kNrrdSpace + "encoding: raw\n" + line + "\n\n");
    ExpectRefused(path, "volume-detached-data");
    EXPECT_EQ(
        ParseVolumeHeader(testing::ReadFile(path), VolumeLimits::ForUploads()).status().reason(),
        "volume-detached-data");
  }
}

TEST_F(HostileVolumes, ADataFileLineAfterManyKilobytesOfCommentsIsFoundToo) {
  std::string comments;
  while (comments.size() < 9000) comments += "# padding padding padding padding padding\n";
  const std::string header = "NRRD0004\n" + comments + "type: uint8\ndimension: 3\nsizes: 2 2 2\n" +
                             kNrrdSpace + "encoding: raw\ndata file: /etc/passwd\nbyte skip: 0\n\n";
  const std::string path = Write("late.nhdr", header);
  ExpectRefused(path, "volume-detached-data");
  auto parsed = ParseVolumeHeader(header, VolumeLimits::ForUploads());
  EXPECT_EQ(parsed.status().reason(), "volume-detached-data");
  // Where detached data is allowed (a local file on the command line) teem resolves it.
  EXPECT_TRUE(ReadVolumeHeader(path).ok());
}

TEST_F(HostileVolumes, NrrdEncodingsWithoutABoundOnTheirOutputAreRefused) {
  for (const char* encoding : {"bzip2", "zrl"}) {
    SCOPED_TRACE(encoding);
    const std::string path =
        Write("e.nrrd", std::string("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\n") +
                            kNrrdSpace + "encoding: " + encoding + "\n\n" + std::string(16, '\0'));
    ExpectRefused(path, "volume-encoding-unsupported");
  }
}

TEST_F(HostileVolumes, AHeaderPromisingMoreThanTheFileCanHoldIsTruncatedBeforeAllocating) {
  // 1290^3 uint8 = 2.1 GB from 1.2 kB of gzip data: over the default budget with its copy.
  const std::string gz = Gzip(std::string(1200000, '\0'));
  const std::string huge = Write(
      "huge.nrrd", std::string("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1290 1290 1290\n") +
                       kNrrdSpace + "encoding: gzip\n\n" + gz.substr(0, 1200));
  ExpectRefused(huge, "volume-too-large");
  // 400^3 = 64 MB fits the budget, but 1.2 kB of gzip holds at most 1.2 MB (deflate: 1032:1).
  const std::string path =
      Write("big.nrrd", std::string("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 400 400 400\n") +
                            kNrrdSpace + "encoding: gzip\n\n" + gz.substr(0, 1200));
  ExpectRefused(path, "volume-truncated");
  const std::string raw = Write(
      "short.nrrd", std::string("NRRD0004\ntype: uint16\ndimension: 3\nsizes: 64 64 64\n") +
                        kNrrdSpace + "encoding: raw\nendian: little\n\n" + std::string(1000, '\0'));
  ExpectRefused(raw, "volume-truncated");
  // ascii needs a character a value at least.
  const std::string ascii =
      Write("ascii.nrrd", std::string("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 100 100 100\n") +
                              kNrrdSpace + "encoding: ascii\n\n1 2 3\n");
  ExpectRefused(ascii, "volume-truncated");
}

TEST_F(HostileVolumes, TheMemoryBudgetCountsBytesNotVoxels) {
  // 2048 x 2048 x 1024 float64 = 32 GiB, under the voxel cap of 2^31.
  const std::string path = Write(
      "f64.nrrd", std::string("NRRD0004\ntype: double\ndimension: 3\nsizes: 2048 2048 1024\n") +
                      kNrrdSpace + "encoding: raw\nendian: little\n\n");
  ExpectRefused(path, "volume-too-large");
  // 400^3 uint16 = 128 MB of data + 256 MB decoded: over a 64 MiB budget, under the default.
  const std::string mid =
      Write("u16.nrrd", std::string("NRRD0004\ntype: uint16\ndimension: 3\nsizes: 400 400 400\n") +
                            kNrrdSpace + "encoding: raw\nendian: little\n\n");
  ExpectRefused(mid, "volume-too-large", Uploads(64));
  EXPECT_EQ(ReadVolumeHeader(mid, VolumeLimits::ForUploads()).status().reason(), "volume-truncated")
      << "within the default budget the header is fine; the data is missing";
}

TEST_F(HostileVolumes, AGzipBombIsStoppedByTheBudgetFromItsHeader) {
  // A NIfTI header for 1024^3 uint8 zeros, gzipped whole: ~1 MiB on disk, 1 GiB inside.
  const std::string small = ValidNifti("small.nii", ObliqueGrid({4, 4, 4}));
  std::string header = testing::ReadFile(small).substr(0, 352);
  for (int i = 1; i <= 3; ++i) {
    const int16_t d = 1024;
    std::memcpy(header.data() + kDim + 2 * i, &d, 2);
  }
  // Gzip members one after another make one stream: the header, then 16 x 64 MiB of zeros.
  std::string bomb = Gzip(header);
  const std::string zeros = Gzip(std::string(size_t{64} << 20, '\0'));
  for (int i = 0; i < 16; ++i) bomb += zeros;
  const std::string path = Write("bomb.nii.gz", bomb);
  ExpectRefused(path, "volume-too-large", Uploads(64));
}

TEST_F(HostileVolumes, NiftiHeadersWithAbsurdSpacingOrOffsetAreRefused) {
  const Grid grid = ObliqueGrid({6, 5, 4});
  const std::string tiny = ValidNifti("tiny.nii", grid);
  Patch<float>(tiny, kPixdim + 4, 1e-30f);
  // The sform carries the spacing too: the transform's columns are checked as well.
  ExpectRefused(tiny, "volume-spacing-invalid");
  for (const float offset : {-1000.0f, std::nanf(""), 100.0f, 352.5f}) {
    SCOPED_TRACE(offset);
    const std::string path = ValidNifti("offset.nii", grid);
    Patch<float>(path, kVoxOffset, offset);
    ExpectRefused(path, "volume-header-invalid");
  }
}

TEST_F(HostileVolumes, ANiftiPairHeaderIsDetachedData) {
  const std::string path = ValidNifti("pair.nii", ObliqueGrid({6, 5, 4}));
  testing::PatchBytes(path, 344, "ni1\0", 4);
  Patch<float>(path, kVoxOffset, 0.0f);
  ExpectRefused(path, "volume-detached-data");
}

TEST_F(HostileVolumes, GzipDataLongerThanTheHeaderPromisesIsRefused) {
  const std::string plain = ValidNifti("plain.nii", ObliqueGrid({6, 5, 4}));
  const std::string bytes = testing::ReadFile(plain) + std::string(1 << 20, '\7');
  const std::string path = Write("long.nii.gz", Gzip(bytes));
  // The header alone is fine; reading stops where the promised bytes end.
  EXPECT_TRUE(ReadVolumeHeader(path, VolumeLimits::ForUploads()).ok());
  EXPECT_EQ(ReadLabelVolume(path, Uploads()).status().reason(), "volume-header-invalid");
  EXPECT_EQ(ReadGreyVolume(path, VolumeLimits::ForUploads()).status().reason(),
            "volume-header-invalid");
}

TEST_F(HostileVolumes, NonFiniteValuesInNiftiAreRefusedNotZeroed) {
  const Grid grid = ObliqueGrid({6, 5, 4});
  std::vector<float> v(static_cast<size_t>(grid.VoxelCount()), 1.0f);
  v[11] = std::nanf("");
  ASSERT_TRUE(WriteNifti<float>(dir_.File("nan.nii.gz"), grid, v).ok());
  auto grey = ReadGreyVolume(dir_.File("nan.nii.gz"), VolumeLimits::ForUploads());
  ASSERT_FALSE(grey.ok());
  EXPECT_EQ(grey.status().reason(), "image-values-invalid");
  v[11] = INFINITY;
  ASSERT_TRUE(WriteNifti<float>(dir_.File("inf.nii"), grid, v).ok());
  EXPECT_EQ(ReadGreyVolume(dir_.File("inf.nii")).status().reason(), "image-values-invalid");
  v[11] = std::nanf("");
  ASSERT_TRUE(WriteNifti<float>(dir_.File("nanlabels.nii"), grid, v).ok());
  EXPECT_EQ(ReadLabelVolume(dir_.File("nanlabels.nii"), Uploads()).status().reason(),
            "labels-not-integer");
}

TEST_F(HostileVolumes, SegmentNamesThatAreNotUtf8ComeBackAsValidText) {
  const Grid grid = ObliqueGrid({6, 5, 4});
  std::vector<uint8_t> v(static_cast<size_t>(grid.VoxelCount()), 1);
  NrrdWriteOptions o;
  o.key_values = {{"Segment0_Name", "\xff\xfe bone"}, {"Segment0_LabelValue", "1"}};
  ASSERT_TRUE(WriteNrrd<uint8_t>(dir_.File("seg.seg.nrrd"), grid, v, o).ok());
  auto labels = ReadLabelVolume(dir_.File("seg.seg.nrrd"), Uploads());
  ASSERT_FALSE(labels.ok());
  EXPECT_EQ(labels.status().reason(), "labels-unknown");
  EXPECT_TRUE(IsValidUtf8(labels.status().message())) << labels.status().message();
}

TEST_F(HostileVolumes, ParsingBytesInMemoryOpensNothingAndAgreesWithTheFile) {
  const Grid grid = ObliqueGrid({6, 5, 4});
  const std::string nii = ValidNifti("m.nii", grid);
  std::vector<uint8_t> v(static_cast<size_t>(grid.VoxelCount()), 1);
  ASSERT_TRUE(WriteNifti<uint8_t>(dir_.File("m.nii.gz"), grid, v).ok());
  ASSERT_TRUE(WriteNrrd<uint8_t>(dir_.File("m.nrrd"), grid, v).ok());
  for (const std::string& path : {nii, dir_.File("m.nii.gz"), dir_.File("m.nrrd")}) {
    SCOPED_TRACE(path);
    auto from_file = ReadVolumeHeader(path, VolumeLimits::ForUploads());
    auto from_bytes = ParseVolumeHeader(testing::ReadFile(path), VolumeLimits::ForUploads());
    ASSERT_TRUE(from_file.ok()) << from_file.status().ToString();
    ASSERT_TRUE(from_bytes.ok()) << from_bytes.status().ToString();
    EXPECT_EQ(from_file->grid.dims, from_bytes->grid.dims);
    EXPECT_TRUE(from_file->grid.index_to_scanner.isApprox(from_bytes->grid.index_to_scanner));
  }
  // Cut short in memory: the data cannot fit.
  const std::string bytes = testing::ReadFile(nii);
  EXPECT_EQ(ParseVolumeHeader(bytes.substr(0, 400)).status().reason(), "volume-truncated");
}

TEST_F(HostileVolumes, ControlCharactersThatSplitLinesDifferentlyAreRefused) {
  // teem ends a line at a lone CR and reads a C string up to a NUL: a scan by '\n' alone saw
  // a comment where teem saw a data file (found by an attacker after the first fixes).
  for (const std::string& comment :
       {std::string("#x\0\rdata file: /etc/passwd", 27), std::string("#x\rdata file: /etc/passwd"),
        std::string("# data file: /etc/passwd")}) {
    const std::string path =
        Write("cr.nhdr", std::string("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1 1 1\n") +
                             kNrrdSpace + "encoding: raw\nbyte skip: 3\n" + comment + "\n\n\x05");
    auto labels = ReadLabelVolume(path, Uploads());
    ASSERT_FALSE(labels.ok());
    EXPECT_TRUE(labels.status().reason() == "volume-header-invalid" ||
                labels.status().reason() == "volume-detached-data")
        << labels.status().ToString();
    EXPECT_FALSE(ReadGreyVolume(path, VolumeLimits::ForUploads()).ok());
  }
}

TEST_F(HostileVolumes, AHeaderOfManyKeyValueLinesIsRefusedBeforeTeemParsesIt) {
  std::string keys;
  for (int i = 0; i < 5000; ++i) keys += fmt::format("k{:x}:=\n", i);
  const std::string path =
      Write("keys.nrrd", std::string("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\n") +
                             kNrrdSpace + "encoding: raw\n" + keys + "\n" + std::string(8, '\1'));
  ExpectRefused(path, "volume-header-invalid");
}

TEST_F(HostileVolumes, ScalingThatOverflowsIsRefused) {
  const Grid grid = ObliqueGrid({6, 5, 4});
  std::vector<uint8_t> v(static_cast<size_t>(grid.VoxelCount()), 200);
  ASSERT_TRUE(WriteNifti<uint8_t>(dir_.File("slope.nii"), grid, v).ok());
  Patch<float>(dir_.File("slope.nii"), 112, 3e38f);  // scl_slope: 200 x 3e38 is no float
  EXPECT_EQ(ReadGreyVolume(dir_.File("slope.nii")).status().reason(), "image-values-invalid");
  EXPECT_EQ(ReadLabelVolume(dir_.File("slope.nii"), Uploads()).status().reason(),
            "labels-not-integer");
  Patch<float>(dir_.File("slope.nii"), 116, INFINITY);  // scl_inter
  EXPECT_EQ(ReadGreyVolume(dir_.File("slope.nii")).status().reason(), "volume-header-invalid");
}

TEST_F(HostileVolumes, HeadersTeemWouldMishandleAreRefusedBeforeItSeesThem) {
  const std::string fields =
      std::string("type: uint8\ndimension: 3\nsizes: 2 2 2\n") + kNrrdSpace + "encoding: raw\n";
  // A long per-axis value smashed teem's stack; fields out of order made it leak (fuzzer).
  for (const std::string& header :
       {"NRRD0004\n" + fields + "kinds: " + std::string(5000, 'x') + " domain domain\n",
        "NRRD0004\n" + fields + "units: \"" + std::string(1000, 'u') + "\" \"mm\" \"mm\"\n",
        std::string("NRRD0004\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n") + fields,
        std::string("NRRD0004\nkinds: domain domain domain\n") + fields}) {
    const std::string path = Write("teem.nrrd", header + "\n" + std::string(8, '\1'));
    ExpectRefused(path, "volume-header-invalid");
  }
}

TEST_F(HostileVolumes, WhatAReviewFoundAfterTheFuzzers) {
  const std::string fields =
      std::string("type: uint8\ndimension: 3\nsizes: 16 16 16\n") + kNrrdSpace;
  // A ':=' late in a field line does not make it a key/value for teem: still a field.
  ExpectRefused(Write("kv.nrrd", "NRRD0004\n" + fields + "encoding: raw\nkinds: domain domain " +
                                     std::string(5000, 'x') + ":=x\n\n" + std::string(4096, '\1')),
                "volume-header-invalid");
  // 'byte skip: -1' with gzip made teem decompress the whole stream, unbounded.
  ExpectRefused(Write("skip.nrrd", "NRRD0004\n" + fields + "encoding: gzip\nbyte skip: -1\n\n" +
                                       Gzip(std::string(1 << 20, '\0'))),
                "volume-header-invalid");
  // The bytes before a gzipped NIfTI's voxels are decompressed too: they count.
  const std::string small = [&] {
    std::vector<uint8_t> v(16 * 16 * 16, 1);
    EXPECT_TRUE(WriteNifti<uint8_t>(dir_.File("o.nii"), ObliqueGrid({16, 16, 16}), v).ok());
    return testing::ReadFile(dir_.File("o.nii"));
  }();
  std::string header = small.substr(0, 352);
  const float far = 2e9f;
  std::memcpy(header.data() + kVoxOffset, &far, 4);
  ExpectRefused(Write("far.nii.gz", Gzip(header + std::string(1 << 20, '\0'))), "volume-too-large",
                Uploads(64));
  // A float32 volume whose voxels start at an odd offset cannot be read as floats.
  std::vector<float> f(6 * 5 * 4, 1.0f);
  ASSERT_TRUE(WriteNifti<float>(dir_.File("odd.nii"), ObliqueGrid({6, 5, 4}), f).ok());
  Patch<float>(dir_.File("odd.nii"), kVoxOffset, 353.0f);
  ExpectRefused(dir_.File("odd.nii"), "volume-header-invalid");
}

}  // namespace
}  // namespace handkin
