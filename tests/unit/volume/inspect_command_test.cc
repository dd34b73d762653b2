// `handkin inspect`: one clear error line and a non-zero exit for bad files.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/volume/volume.h"
#include "tests/support/temp_dir.h"
#include "tests/support/volumes.h"

namespace handkin {
namespace {

using testing::RunHandkin;
using testing::TempDir;

TEST(InspectCommand, DescribesAGoodLabelMap) {
  TempDir dir;
  const Grid grid = testing::ObliqueGrid();
  const auto slabs = testing::SlabLabels(grid, 4);
  ASSERT_TRUE(WriteNifti<uint8_t>(dir.File("l.nii.gz"), grid,
                                  std::vector<uint8_t>(slabs.begin(), slabs.end()))
                  .ok());
  const auto r = RunHandkin("inspect --json " + dir.File("l.nii.gz"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["format"], "NIfTI-1");
  EXPECT_EQ(j["grid"]["dims"], nlohmann::json::array({24, 20, 16}));
  EXPECT_GT(j["bones"]["MC1"]["voxels"].get<int>(), 0);
  EXPECT_EQ(j["bones"]["PD5"]["voxels"], 0);
}

// A lab's map: its own label values, named in an ITK-SNAP label description file, and a carpal
// the model has no bone for. Strict by default; --other background or --label-table read it.
TEST(InspectCommand, ReadsOtherStructuresAndLabelTablesWhenAsked) {
  TempDir dir;
  const Grid grid = testing::ObliqueGrid();
  std::vector<uint8_t> labels;
  for (uint8_t v : testing::SlabLabels(grid, 4)) labels.push_back(v == 0 ? 0 : v + 100);
  labels[0] = 25;  // the scaphoid
  ASSERT_TRUE(WriteNifti<uint8_t>(dir.File("l.nii.gz"), grid, labels).ok());
  const auto strict = RunHandkin("inspect " + dir.File("l.nii.gz"));
  EXPECT_EQ(strict.exit_code, 1);
  EXPECT_NE(strict.err.find("[labels-unknown]"), std::string::npos) << strict.err;

  // Label values 101..104 as the lab's tool names them, and the scaphoid.
  testing::WriteFile(dir.File("labels.txt"),
                     "# ITK-SnAP Label Description File\n"
                     "    0     0    0    0        0  0  0    \"Clear Label\"\n"
                     "  101   255    0    0        1  1  1    \"Metacarpal I\"\n"
                     "  102     0  255    0        1  1  1    \"Thumb proximal phalanx\"\n"
                     "  103     0    0  255        1  1  1    \"Thumb distal phalanx\"\n"
                     "  104   255  255    0        1  1  1    \"Left MC2\"\n"
                     "   25   205  133   63        1  1  1    \"Scaphoid\"\n");
  const auto table = RunHandkin("inspect --json --label-table " + dir.File("labels.txt") + " " +
                                dir.File("l.nii.gz"));
  ASSERT_EQ(table.exit_code, 0) << table.err;
  const auto j = nlohmann::json::parse(table.out);
  EXPECT_GT(j["bones"]["MC1"]["voxels"].get<int>(), 0) << table.out;
  EXPECT_GT(j["bones"]["MC2"]["voxels"].get<int>(), 0) << table.out;
  // Every match shown before it is used.
  EXPECT_NE(table.err.find("MC1   <- 'Metacarpal I'"), std::string::npos) << table.err;
  EXPECT_NE(table.err.find("other <- 'Scaphoid'"), std::string::npos) << table.err;

  const auto other = RunHandkin(
      "inspect --json --labels MC1:101,PP1:102,PD1:103,MC2:104 "
      "--other background " +
      dir.File("l.nii.gz"));
  ASSERT_EQ(other.exit_code, 0) << other.err;
  EXPECT_EQ(nlohmann::json::parse(other.out)["unknown_labels"][0][0], 25) << other.out;

  testing::WriteFile(dir.File("twice.txt"), "101 PP2\n102 index_proximal_phalanx\n");
  const auto twice =
      RunHandkin("inspect --label-table " + dir.File("twice.txt") + " " + dir.File("l.nii.gz"));
  EXPECT_EQ(twice.exit_code, 1);
  EXPECT_NE(twice.err.find("[label-table-ambiguous]"), std::string::npos) << twice.err;
}

TEST(InspectCommand, BadFilesGiveOneErrorLineAndExitNonZero) {
  TempDir dir;
  testing::WriteFile(dir.File("junk.nii"), std::string(1000, 'j'));
  const auto r = RunHandkin("inspect " + dir.File("junk.nii"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(r.out.empty());
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("[volume-wrong-magic]"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.rfind("handkin: error: ", 0), 0u) << r.err;
}

}  // namespace
}  // namespace handkin
