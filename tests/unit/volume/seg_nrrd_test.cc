// 3D Slicer segmentations (.seg.nrrd): bones found by segment name, in 3-D and layered 4-D.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "core/volume/volume.h"
#include "tests/support/temp_dir.h"
#include "tests/support/volumes.h"

namespace handkin {
namespace {

using testing::ObliqueGrid;
using testing::TempDir;

std::vector<std::pair<std::string, std::string>> Segments(
    const std::vector<std::tuple<std::string, int, int>>& segments) {
  std::vector<std::pair<std::string, std::string>> kv;
  for (size_t i = 0; i < segments.size(); ++i) {
    const auto& [name, value, layer] = segments[i];
    kv.push_back({fmt::format("Segment{}_Name", i), name});
    kv.push_back({fmt::format("Segment{}_LabelValue", i), std::to_string(value)});
    kv.push_back({fmt::format("Segment{}_Layer", i), std::to_string(layer)});
  }
  return kv;
}

TEST(SegNrrd, BonesAreFoundBySegmentName) {
  TempDir dir;
  const Grid grid = ObliqueGrid();
  const auto slabs = testing::SlabLabels(grid, 3);
  std::vector<uint8_t> v(slabs.begin(), slabs.end());
  NrrdWriteOptions options;
  options.key_values = Segments({{"MC2", 1, 0}, {"pp2", 2, 0}, {"PM2", 3, 0}});
  const std::string path = dir.File("hand.seg.nrrd");
  ASSERT_TRUE(WriteNrrd<uint8_t>(path, grid, v, options).ok());

  auto header = ReadVolumeHeader(path);
  ASSERT_TRUE(header.ok());
  ASSERT_EQ(header->segments.size(), 3u);
  EXPECT_EQ(header->segments[1].name, "pp2");

  auto labels = ReadLabelVolume(path);  // all bones the segments name must be present
  ASSERT_TRUE(labels.ok()) << labels.status().ToString();
  EXPECT_EQ(labels->mapping.ToString(), "MC2:1,PP2:2,PM2:3");
  for (size_t i = 0; i < v.size(); ++i) {
    const uint8_t want =
        v[i] == 0 ? 0
                  : LabelVolume::CodeOf(std::array{Bone::kMC2, Bone::kPP2, Bone::kPM2}[v[i] - 1]);
    ASSERT_EQ(labels->bone_codes[i], want);
  }
}

TEST(SegNrrd, LayeredSegmentationsAreMerged) {
  TempDir dir;
  const Grid grid = ObliqueGrid({12, 10, 8});
  const int64_t n = grid.VoxelCount();
  // Two layers: layer 0 holds MC3 (value 1) in the lower half, layer 1 holds PP3 (value 1) in
  // the upper half; both layers share label value 1, as Slicer writes them.
  std::vector<uint8_t> v(static_cast<size_t>(2 * n), 0);
  for (int64_t p = 0; p < n; ++p) {
    const bool lower = p < n / 2;
    v[static_cast<size_t>(2 * p + (lower ? 0 : 1))] = 1;
  }
  NrrdWriteOptions options;
  options.layers = 2;
  options.key_values = Segments({{"MC3", 1, 0}, {"PP3", 1, 1}});
  const std::string path = dir.File("layers.seg.nrrd");
  ASSERT_TRUE(WriteNrrd<uint8_t>(path, grid, v, options).ok());
  auto labels = ReadLabelVolume(path);
  ASSERT_TRUE(labels.ok()) << labels.status().ToString();
  EXPECT_EQ(labels->grid.dims, grid.dims);
  EXPECT_EQ(labels->voxel_counts[Index(Bone::kMC3)], n / 2);
  EXPECT_EQ(labels->voxel_counts[Index(Bone::kPP3)], n - n / 2);
  EXPECT_EQ(labels->bone_codes[0], LabelVolume::CodeOf(Bone::kMC3));
  EXPECT_EQ(labels->bone_codes[static_cast<size_t>(n - 1)], LabelVolume::CodeOf(Bone::kPP3));
}

// Segment names as labs give them in Slicer are matched to bones as label tables' are.
TEST(SegNrrd, SegmentNamesAsLabsWriteThemAreBones) {
  TempDir dir;
  const Grid grid = ObliqueGrid();
  const auto slabs = testing::SlabLabels(grid, 2);
  std::vector<uint8_t> v(slabs.begin(), slabs.end());
  NrrdWriteOptions options;
  options.key_values = Segments({{"Left index proximal phalanx", 1, 0}, {"R_MC2", 2, 0}});
  const std::string path = dir.File("names.seg.nrrd");
  ASSERT_TRUE(WriteNrrd<uint8_t>(path, grid, v, options).ok());
  auto labels = ReadLabelVolume(path);
  ASSERT_TRUE(labels.ok()) << labels.status().ToString();
  EXPECT_EQ(labels->BonesPresent(), (std::vector<Bone>{Bone::kMC2, Bone::kPP2}));
  // Not clearly one bone: another structure, refused by default like any other.
  options.key_values = Segments({{"Metacarpal", 1, 0}, {"R_MC2", 2, 0}});
  ASSERT_TRUE(WriteNrrd<uint8_t>(path, grid, v, options).ok());
  EXPECT_EQ(ReadLabelVolume(path).status().reason(), "labels-unknown");
}

TEST(SegNrrd, SegmentsThatAreNotBonesNeedPermissionOrAMapping) {
  TempDir dir;
  const Grid grid = ObliqueGrid();
  const auto slabs = testing::SlabLabels(grid, 2);
  std::vector<uint8_t> v(slabs.begin(), slabs.end());
  NrrdWriteOptions options;
  options.key_values = Segments({{"MC4", 1, 0}, {"Trapezium", 2, 0}});
  const std::string path = dir.File("extra.seg.nrrd");
  ASSERT_TRUE(WriteNrrd<uint8_t>(path, grid, v, options).ok());

  auto strict = ReadLabelVolume(path);
  ASSERT_FALSE(strict.ok());
  EXPECT_EQ(strict.status().reason(), "labels-unknown");
  EXPECT_NE(strict.status().message().find("'Trapezium'"), std::string::npos);

  LabelReadOptions allow;
  allow.allow_unknown_labels = true;
  auto lenient = ReadLabelVolume(path, allow);
  ASSERT_TRUE(lenient.ok()) << lenient.status().ToString();
  EXPECT_EQ(lenient->BonesPresent(), std::vector<Bone>{Bone::kMC4});

  LabelReadOptions mapped;
  mapped.mapping = *LabelMapping::Parse("PP4:1,MC5:2");
  auto remapped = ReadLabelVolume(path, mapped);
  ASSERT_TRUE(remapped.ok());
  EXPECT_EQ(remapped->BonesPresent(), (std::vector<Bone>{Bone::kPP4, Bone::kMC5}));
}

}  // namespace
}  // namespace handkin
