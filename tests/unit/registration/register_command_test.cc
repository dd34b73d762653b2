// `handkin register`: docs/design.md's pose JSON on stdout; bad input one error line.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/geometry/rotation.h"
#include "core/io/json_geometry.h"
#include "core/phantom/phantom.h"
#include "core/phantom/truth_json.h"
#include "core/util/thread_pool.h"
#include "core/volume/volume.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

TEST(RegisterCommand, PrintsPoseJsonCloseToTheTruth) {
  testing::TempDir dir;
  auto r = testing::RunHandkin("phantom --quiet --out " + dir.File("h") +
                               " --postures 1 --voxel 0.5 --bones MC3,PP3,PM3 --seed 4");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = testing::RunHandkin("register --quiet --json --repeats 30 " +
                          dir.File("h/p00_labels.nii.gz") + " " + dir.File("h/p01_labels.nii.gz") +
                          " --ref-image " + dir.File("h/p00_image.nii.gz") + " --image " +
                          dir.File("h/p01_image.nii.gz"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["poses"].size(), 3u);
  const PhantomTruth truth = *ReadPhantomTruth(dir.File("h/truth.json"));
  for (const auto& pose : j["poses"]) {
    for (const char* field : {"posture", "bone", "rotation", "quaternion", "translation_mm",
                              "centroid_mm", "sigma_r_deg", "sigma_t_mm", "repeats", "clusters",
                              "chosen_cluster", "status", "flags"}) {
      EXPECT_TRUE(pose.contains(field)) << field;
    }
    EXPECT_EQ(pose["posture"], "p01");  // from the file name
    const Bone bone = *BoneFromName(pose["bone"].get<std::string>());
    const RigidTransform motion = *MotionFromBonePoseJson(pose);
    EXPECT_LT(RadToDeg(AngDist(motion.rotation, truth.postures[1].poses[Index(bone)].rotation)),
              2.0)
        << pose["bone"];
    EXPECT_GE(pose["clusters"][0]["size"].get<int>(), 10);
  }
}

TEST(RegisterCommand, FindsTheBonesInAnUnsegmentedImageAndWritesTheirPropagatedLabels) {
  testing::TempDir dir;
  auto r = testing::RunHandkin("phantom --quiet --out " + dir.File("h") +
                               " --postures 1 --voxel 0.5 --bones MC2,PP2,PM2 --seed 4");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = testing::RunHandkin(
      "register --quiet --json --repeats 30 " + dir.File("h/p00_labels.nii.gz") + " --ref-image " +
      dir.File("h/p00_image.nii.gz") + " --image " + dir.File("h/p01_image.nii.gz") +
      " --posture p01 --propagated " + dir.File("p01_propagated.nii.gz"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["poses"].size(), 3u);
  const PhantomTruth truth = *ReadPhantomTruth(dir.File("h/truth.json"));
  for (const auto& pose : j["poses"]) {
    const Bone bone = *BoneFromName(pose["bone"].get<std::string>());
    const RigidTransform motion = *MotionFromBonePoseJson(pose);
    EXPECT_LT(RadToDeg(AngDist(motion.rotation, truth.postures[1].poses[Index(bone)].rotation)),
              2.0)
        << pose["bone"];
  }
  // The propagated label map lies on the posture image's grid and covers its bones.
  LabelReadOptions some;  // three bones of the mapping's 19
  some.require_all_bones = false;
  const auto propagated = ReadLabelVolume(dir.File("p01_propagated.nii.gz"), some);
  ASSERT_TRUE(propagated.ok()) << propagated.status().ToString();
  const auto segmented = *ReadLabelVolume(dir.File("h/p01_labels.nii.gz"), some);
  EXPECT_LT(propagated->grid.CornerDistance(segmented.grid), 1e-3);
  for (Bone b : {Bone::kMC2, Bone::kPP2, Bone::kPM2}) {
    EXPECT_GT(propagated->voxel_counts[Index(b)], segmented.voxel_counts[Index(b)] / 2)
        << NameOf(b);
  }
}

TEST(RegisterCommand, BadInputGivesOneErrorLine) {
  testing::TempDir dir;
  testing::WriteFile(dir.File("junk.nii"), std::string(400, 'x'));
  for (const std::string& args : std::vector<std::string>{
           "register " + dir.File("junk.nii") + " " + dir.File("junk.nii"),
           "register --repeats 0 a.nii b.nii", "register --bones XX a.nii b.nii",
           // point sets instead of label maps: one source for each side, and a real file
           "register --ref-points a.pts", "register a.nii b.nii --ref-points a.pts",
           "register --ref-points " + dir.File("junk.nii") + " --points " + dir.File("junk.nii"),
           "register a.nii b.nii --out /nonexistent-dir/poses.json",
           // into an unsegmented image: the reference image is needed, --bones is not allowed,
           // --propagated needs the image path, and the files must be volumes
           "register a.nii --image b.nii",
           "register a.nii --ref-image r.nii --image b.nii --bones MC2",
           "register a.nii b.nii --propagated out.nii.gz",
           "register " + dir.File("junk.nii") + " --ref-image " + dir.File("junk.nii") +
               " --image " + dir.File("junk.nii")}) {
    const auto r = testing::RunHandkin(args);
    EXPECT_EQ(r.exit_code, 1) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
  }
}

}  // namespace
}  // namespace handkin
