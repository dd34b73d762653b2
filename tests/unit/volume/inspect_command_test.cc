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
