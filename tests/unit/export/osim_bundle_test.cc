// Bone meshes and the zipped bundle: surfaces that enclose what was segmented, written where
// the model says, in each bone's frame; the zip holds everything the model names.
#include "core/export/osim_bundle.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <pugixml.hpp>
#include <set>

#include "core/export/bone_mesh.h"
#include "core/export/vtp_writer.h"
#include "core/phantom/phantom.h"
#include "core/util/thread_pool.h"
#include "tests/support/osim_checks.h"
#include "tests/support/temp_dir.h"

namespace handkin {
namespace {

using testing::TempDir;

// A ball of radius r voxels on an oblique, anisotropic grid.
LabelVolume Ball(double r_mm) {
  LabelVolume v;
  v.grid = Grid::AxisAligned({48, 48, 30}, {0.5, 0.5, 0.8}, {-12, -12, -12});
  v.bone_codes.assign(v.grid.VoxelCount(), 0);
  for (int64_t k = 0; k < v.grid.dims[2]; ++k)
    for (int64_t j = 0; j < v.grid.dims[1]; ++j)
      for (int64_t i = 0; i < v.grid.dims[0]; ++i) {
        const Eigen::Vector3d x = v.grid.IndexToScanner(Eigen::Vector3d(i, j, k));
        if (x.norm() <= r_mm) {
          v.bone_codes[v.grid.Linear(i, j, k)] = LabelVolume::CodeOf(Bone::kPP2);
          ++v.voxel_counts[Index(Bone::kPP2)];
        }
      }
  return v;
}

// Every edge shared by exactly two triangles, in opposite directions: closed and oriented.
bool ClosedAndOriented(const TriangleMesh& m) {
  std::map<std::pair<int, int>, int> edges;
  for (const auto& t : m.triangles)
    for (int e = 0; e < 3; ++e) ++edges[{t[e], t[(e + 1) % 3]}];
  for (const auto& [e, n] : edges) {
    const auto back = edges.find({e.second, e.first});
    if (n != 1 || back == edges.end() || back->second != 1) return false;
  }
  return true;
}

TEST(BoneMesh, EnclosesTheSegmentedSolidOnAnAnisotropicGrid) {
  const LabelVolume ball = Ball(9.0);
  const TriangleMesh m = BoneSurfaceMesh(ball, Bone::kPP2).value();
  EXPECT_TRUE(ClosedAndOriented(m));
  EXPECT_GT(m.SignedVolume(), 0);
  const double voxels = ball.voxel_counts[Index(Bone::kPP2)] * ball.grid.VoxelVolume();
  // The level set wraps the voxels' outer faces, a little outside the staircase's mean.
  EXPECT_NEAR(m.SignedVolume() / voxels, 1.0, 0.08);
  EXPECT_LT(m.SolidCentroid().norm(), 0.1);
  for (const Eigen::Vector3d& v : m.vertices) EXPECT_NEAR(v.norm(), 9.0, 0.6);
  EXPECT_LE(m.triangles.size(), 6000u);
  EXPECT_EQ(BoneSurfaceMesh(ball, Bone::kPP3).status().reason(), "bone-missing");
}

// A bone whose box is too large to mesh (a stray voxel far off, a hostile map) is refused
// before any memory is taken for it, and left out of the meshes of every bone.
TEST(BoneMesh, ABoneTooLargeToMeshIsRefused) {
  LabelVolume ball = Ball(9.0);
  BoneMeshOptions small;
  small.max_box_voxels = 20000;  // the ball's box is about 36 x 36 x 23 + the band
  EXPECT_EQ(BoneSurfaceMesh(ball, Bone::kPP2, small).status().reason(), "bone-too-large");
  EXPECT_FALSE(BoneSurfaceMeshes(ball, small)[Index(Bone::kPP2)]);
  EXPECT_TRUE(BoneSurfaceMeshes(ball)[Index(Bone::kPP2)]);
}

TEST(BoneMesh, DecimatesToTheTriangleBudget) {
  const LabelVolume ball = Ball(11.0);
  BoneMeshOptions fine, coarse;
  fine.max_triangles = 100000;
  coarse.max_triangles = 1500;
  const TriangleMesh a = BoneSurfaceMesh(ball, Bone::kPP2, fine).value();
  const TriangleMesh b = BoneSurfaceMesh(ball, Bone::kPP2, coarse).value();
  EXPECT_GT(a.triangles.size(), 3000u);
  EXPECT_LE(b.triangles.size(), 1500u);
  EXPECT_TRUE(ClosedAndOriented(b));
  EXPECT_NEAR(b.SignedVolume() / a.SignedVolume(), 1.0, 0.03);
  std::string why;
  coarse.max_triangles = 10;
  EXPECT_FALSE(coarse.IsValid(&why));
  EXPECT_FALSE(BoneSurfaceMesh(ball, Bone::kPP2, coarse).ok());
}

TEST(VtpWriter, WritesPolyDataVtkReads) {
  const TriangleMesh m = BoneSurfaceMesh(Ball(6.0), Bone::kPP2).value();
  pugi::xml_document doc;
  ASSERT_TRUE(doc.load_string(VtpPolyData(m).c_str()));
  pugi::xml_node piece = doc.child("VTKFile").child("PolyData").child("Piece");
  EXPECT_EQ(std::string(doc.child("VTKFile").attribute("type").value()), "PolyData");
  EXPECT_EQ(piece.attribute("NumberOfPoints").as_ullong(), m.vertices.size());
  EXPECT_EQ(piece.attribute("NumberOfPolys").as_ullong(), m.triangles.size());
  std::istringstream offsets(
      piece.child("Polys").find_child_by_attribute("DataArray", "Name", "offsets").child_value());
  size_t n = 0, last = 0;
  for (size_t o; offsets >> o; ++n) last = o;
  EXPECT_EQ(n, m.triangles.size());
  EXPECT_EQ(last, 3 * m.triangles.size());
}

TEST(OsimBundle, HoldsTheModelAndEveryMeshItNamesInBoneFrames) {
  TempDir dir;
  ThreadPool pool(2);
  PhantomOptions o;
  o.seed = 3;
  o.postures.count = 1;
  o.scan.voxel_mm = Eigen::Vector3d::Constant(0.6);
  o.scan.acquisition_voxel_mm = Eigen::Vector3d::Constant(1.2);
  o.scan.image = false;
  o.model.sdf_spacing_mm = 0.5;
  o.scan.missing_slab_probability = 0;  // whole bones, so volumes compare
  auto written = WritePhantom(o, dir.path().string(), pool, NoProgress());
  ASSERT_TRUE(written.ok()) << written.status().ToString();
  const PhantomTruth& truth = *written;
  auto read = ReadLabelVolume((dir.path() / truth.postures[0].labels_file).string());
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  const LabelVolume& labels = *read;
  const nlohmann::json model = testing::TruthModelJson(truth);
  int calls = 0;
  OsimBundleOptions options;
  options.name = "phantom_hand";
  options.progress = [&](int, int, std::string_view) { ++calls; };
  const std::string zip_path = dir.File("bundle.zip");
  auto summary =
      WriteOsimBundle(testing::KinematicsFromJson(model).value(), labels, zip_path, options);
  ASSERT_TRUE(summary.ok()) << summary.status().ToString();
  const OsimBundleSummary& s = *summary;
  EXPECT_EQ(s.bodies, kBoneCount);
  EXPECT_EQ(s.meshes, kBoneCount);
  EXPECT_GT(calls, 1);

  const auto entries = testing::ReadZip(zip_path);
  ASSERT_TRUE(entries.count("phantom_hand/phantom_hand.osim"));
  std::set<std::string> files;
  for (const auto& [name, bytes] : entries)
    if (name.rfind("phantom_hand/", 0) == 0) files.insert(name.substr(13));
  const std::string& xml = entries.at("phantom_hand/phantom_hand.osim");
  const auto problems = testing::ValidateOsim(xml, &files);
  EXPECT_TRUE(problems.empty()) << ::testing::PrintToString(problems);

  // The picture of the hand with its axes: every bone in both views, every axis of the
  // model's joints in both.
  ASSERT_TRUE(entries.count("phantom_hand/preview.svg"));
  pugi::xml_document preview;
  ASSERT_TRUE(preview.load_string(entries.at("phantom_hand/preview.svg").c_str()));
  size_t bone_paths = 0, axis_lines = 0, axes = 0;
  for (pugi::xml_node n : preview.child("svg").children("path")) bone_paths += !!n.child("title");
  for (pugi::xml_node n : preview.child("svg").children("line")) axis_lines += !!n.child("title");
  const ModelKinematics kinematics = testing::KinematicsFromJson(model).value();
  for (const JointInfo& j : AllJoints())
    if (kinematics.fitted[Index(j.joint)]) axes += kinematics.axes[Index(j.joint)].axes.size();
  EXPECT_GT(axes, 0u);
  EXPECT_EQ(bone_paths, 2u * kBoneCount);
  EXPECT_EQ(axis_lines, 2 * axes);

  // Each mesh lies in its bone's frame (origin at the model's centroid, the default frame's
  // axes): the enclosed solid's centroid where the segmentation's is, its volume the
  // segmented volume, in metres.
  const auto mass = BoneMassProperties(labels);
  for (const BoneInfo& b : AllBones()) {
    const std::string name = fmt::format("phantom_hand/Geometry/{}.vtp", b.name);
    ASSERT_TRUE(entries.count(name)) << name;
    pugi::xml_document doc;
    ASSERT_TRUE(doc.load_string(entries.at(name).c_str()));
    pugi::xml_node piece = doc.child("VTKFile").child("PolyData").child("Piece");
    TriangleMesh m;
    std::istringstream pts(piece.child("Points").child("DataArray").child_value());
    for (double x, y, z; pts >> x >> y >> z;) m.vertices.emplace_back(x, y, z);
    std::istringstream con(piece.child("Polys")
                               .find_child_by_attribute("DataArray", "Name", "connectivity")
                               .child_value());
    for (int a, c, d; con >> a >> c >> d;) m.triangles.push_back({a, c, d});
    EXPECT_LE(m.triangles.size(), 6000u) << b.name;
    const Eigen::Vector3d segmented =
        mass[Index(b.bone)]->centroid_mm - truth.centroids[Index(b.bone)];
    // Marching cubes cuts the corners of parts a few voxels across (this phantom's distal
    // phalanges are 300-1,000 voxels of 0.6 mm): bigger bones come out within a few percent.
    const int64_t voxels = labels.voxel_counts[Index(b.bone)];
    EXPECT_LT((m.SolidCentroid() * 1e3 - segmented).norm(), voxels > 2000 ? 0.2 : 0.6) << b.name;
    const double voxels_m3 = voxels * labels.grid.VoxelVolume() * 1e-9;
    EXPECT_NEAR(m.SignedVolume() / voxels_m3, 1.0, voxels > 2000 ? 0.05 : 0.2) << b.name;
  }
}

// The command line: the same bundle from files; bad input is one error line and exit 1.
TEST(OsimBundle, HandkinExportWritesItFromFiles) {
  TempDir dir;
  ThreadPool pool(2);
  PhantomOptions o;
  o.seed = 4;
  o.postures.count = 1;
  o.scan.voxel_mm = Eigen::Vector3d::Constant(0.8);
  o.scan.acquisition_voxel_mm = Eigen::Vector3d::Constant(1.6);
  o.scan.image = false;
  o.bones = {Bone::kMC2, Bone::kPP2, Bone::kPM2, Bone::kPD2};
  const PhantomTruth truth = WritePhantom(o, dir.path().string(), pool, NoProgress()).value();
  testing::WriteFile(dir.File("model.json"), testing::TruthModelJson(truth).dump());
  const std::string labels = (dir.path() / truth.postures[0].labels_file).string();
  const auto ok =
      testing::RunHandkin(fmt::format("export {} --reference {} --out {} --quiet",
                                      dir.File("model.json"), labels, dir.File("out.zip")));
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_NE(ok.out.find("4 meshes"), std::string::npos) << ok.out;
  const auto entries = testing::ReadZip(dir.File("out.zip"));
  EXPECT_TRUE(entries.count("handkin_hand/handkin_hand.osim"));
  EXPECT_TRUE(entries.count("handkin_hand/Geometry/PD2.vtp"));

  testing::WriteFile(dir.File("bad.json"), "{\"joints\": 3}");
  const auto bad = testing::RunHandkin(fmt::format(
      "export {} --reference {} --out {}", dir.File("bad.json"), labels, dir.File("bad.zip")));
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("model-invalid"), std::string::npos) << bad.err;
  const auto missing =
      testing::RunHandkin(fmt::format("export {} --reference {} --out {}", dir.File("model.json"),
                                      dir.File("none.nii"), dir.File("bad.zip")));
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("volume-unreadable"), std::string::npos) << missing.err;
  EXPECT_FALSE(std::filesystem::exists(dir.File("bad.zip")));
}

TEST(OsimBundle, RefusesBadOptionsAndModels) {
  OsimBundleOptions options;
  options.name = "../evil";
  const LabelVolume ball = Ball(5.0);
  TempDir dir;
  const ModelKinematics model{};  // not looked at: the options are refused first
  EXPECT_EQ(WriteOsimBundle(model, ball, dir.File("a.zip"), options).status().reason(),
            "export-options-invalid");
  EXPECT_FALSE(std::filesystem::exists(dir.File("a.zip")));
  EXPECT_EQ(testing::KinematicsFromJson(nlohmann::json::object()).status().reason(),
            "model-invalid");
}

}  // namespace
}  // namespace handkin
