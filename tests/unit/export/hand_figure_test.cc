// The picture of the hand and its axes: two views drawn from the hand frame, each bone's
// outline where its voxels project (on fine and coarse, anisotropic grids), each fitted
// joint's axes through the point nearest the joint, their 95 % regions where known, and a left
// hand drawn as a mirror image of a right one.
#include "core/export/hand_figure.h"

#include <gtest/gtest.h>

#include <cmath>
#include <pugixml.hpp>
#include <regex>
#include <sstream>

namespace handkin {
namespace {

// Two boxes standing for MC2 (below) and PP2 (above it, distal = +y), in mm.
LabelVolume TwoBones(const Eigen::Vector3d& spacing) {
  LabelVolume v;
  const Eigen::Vector3d origin(-20, -40, -10);
  const Eigen::Vector3d size(40, 90, 20);
  v.grid = Grid::AxisAligned(
      {static_cast<int64_t>(size.x() / spacing.x()), static_cast<int64_t>(size.y() / spacing.y()),
       static_cast<int64_t>(size.z() / spacing.z())},
      spacing, origin);
  v.bone_codes.assign(v.grid.VoxelCount(), 0);
  for (int64_t k = 0; k < v.grid.dims[2]; ++k)
    for (int64_t j = 0; j < v.grid.dims[1]; ++j)
      for (int64_t i = 0; i < v.grid.dims[0]; ++i) {
        const Eigen::Vector3d x = v.grid.IndexToScanner(Eigen::Vector3d(i, j, k));
        std::optional<Bone> bone;
        // MC2: 10 wide (x), 40 long (y), 6 thick (z), centred at x = 5; PP2: 8 x 25 x 5 at x = -5.
        if (std::abs(x.x() - 5) <= 5 && x.y() >= -35 && x.y() <= 5 && std::abs(x.z()) <= 3)
          bone = Bone::kMC2;
        if (std::abs(x.x() + 5) <= 4 && x.y() >= 10 && x.y() <= 35 && std::abs(x.z()) <= 2.5)
          bone = Bone::kPP2;
        if (!bone) continue;
        v.bone_codes[v.grid.Linear(i, j, k)] = LabelVolume::CodeOf(*bone);
        ++v.voxel_counts[Index(*bone)];
      }
  return v;
}

// MCP2 a hinge about the radial axis (x) through the point between the two bones.
ModelKinematics Hinge(const HandFrame& frame, bool with_uncertainty) {
  ModelKinematics m;
  m.frame = frame;
  m.centroids[Index(Bone::kMC2)] = {5, -15, 0};
  m.centroids[Index(Bone::kPP2)] = {-5, 22.5, 0};
  m.has_centroid[Index(Bone::kMC2)] = m.has_centroid[Index(Bone::kPP2)] = true;
  const int j = Index(Joint::kMCP2);
  m.fitted[j] = true;
  m.axes[j].type = JointType::k1a;
  m.axes[j].axes = {{Eigen::Vector3d::UnitX(), Eigen::Vector3d(30, 7, 0)}};
  if (with_uncertainty) m.uncertainty[j] = {{2.0, 0.5, "bootstrap", 200}};
  return m;
}

struct Box {
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  double W() const { return x1 - x0; }
  double H() const { return y1 - y0; }
};

// The bounding box of a path's points and its number of rings.
Box PathBox(const std::string& d, int* rings) {
  Box b;
  *rings = 0;
  std::regex point("([ML])([-0-9.]+) ([-0-9.]+)");
  for (auto it = std::sregex_iterator(d.begin(), d.end(), point); it != std::sregex_iterator();
       ++it) {
    if ((*it)[1] == "M") ++*rings;
    const double x = std::stod((*it)[2]), y = std::stod((*it)[3]);
    b.x0 = std::min(b.x0, x), b.x1 = std::max(b.x1, x);
    b.y0 = std::min(b.y0, y), b.y1 = std::max(b.y1, y);
  }
  return b;
}

struct Parsed {
  pugi::xml_document doc;
  std::vector<std::pair<std::string, Box>> bones;  // in document order: view 1, then view 2
  std::vector<int> rings;
  std::vector<pugi::xml_node> axes;  // the axes' lines
};

void Parse(const std::string& svg, Parsed* p) {
  ASSERT_TRUE(p->doc.load_string(svg.c_str())) << svg.substr(0, 300);
  pugi::xml_node root = p->doc.child("svg");
  ASSERT_TRUE(root);
  for (pugi::xml_node n : root.children("path")) {
    if (!n.child("title")) continue;  // the cones have none
    int rings = 0;
    p->bones.push_back({n.child_value("title"), PathBox(n.attribute("d").value(), &rings)});
    p->rings.push_back(rings);
  }
  for (pugi::xml_node n : root.children("line"))
    if (n.child("title")) p->axes.push_back(n);
}

TEST(HandFigure, OutlinesEachBoneWhereItsVoxelsProjectInBothViews) {
  for (const Eigen::Vector3d& spacing :
       {Eigen::Vector3d(0.4, 0.4, 0.4), Eigen::Vector3d(0.8, 0.8, 0.8),
        Eigen::Vector3d(0.4, 0.4, 0.8)}) {
    SCOPED_TRACE(spacing.transpose());
    const auto svg = HandFigureSvg(TwoBones(spacing), Hinge(HandFrame{}, false));
    ASSERT_TRUE(svg.ok()) << svg.status().ToString();
    Parsed p;
    Parse(*svg, &p);
    ASSERT_EQ(p.bones.size(), 4u);  // two bones, two views
    for (int r : p.rings) EXPECT_EQ(r, 1) << "a bone's outline is one ring, with no holes";
    EXPECT_EQ(p.bones[0].first, "MC2");
    EXPECT_EQ(p.bones[1].first, "PP2");
    // One scale for both views: px per mm from MC2's length in the back view (40 mm).
    const Box& mc2 = p.bones[0].second;
    const double scale = mc2.H() / 40.0;
    const double tol = 2.0 * spacing.maxCoeff() + 0.5;  // mm: a voxel each side, the simplifier
    EXPECT_NEAR(mc2.W() / scale, 10, tol);
    EXPECT_NEAR(p.bones[1].second.W() / scale, 8, tol);
    EXPECT_NEAR(p.bones[1].second.H() / scale, 25, tol);
    // From the thumb's side the thickness shows: MC2 6 mm, PP2 5 mm, lengths the same.
    EXPECT_NEAR(p.bones[2].second.W() / scale, 6, tol);
    EXPECT_NEAR(p.bones[2].second.H() / scale, 40, tol);
    EXPECT_NEAR(p.bones[3].second.W() / scale, 5, tol);
    // Distal is up: PP2 above MC2 (SVG y grows downward).
    EXPECT_LT(p.bones[1].second.y1, mc2.y0);
  }
}

TEST(HandFigure, DrawsAxesThroughThePointNearestTheJointInTheirDirection) {
  const auto svg = HandFigureSvg(TwoBones({0.5, 0.5, 0.5}), Hinge(HandFrame{}, false));
  ASSERT_TRUE(svg.ok());
  Parsed p;
  Parse(*svg, &p);
  ASSERT_EQ(p.axes.size(), 2u);  // MCP2's one axis in each view
  const Box& mc2 = p.bones[0].second;
  const double scale = mc2.H() / 40.0;
  auto at = [](pugi::xml_node n, const char* a) { return n.attribute(a).as_double(); };
  // Back view: the radial axis is horizontal, 24 mm long (12 mm each side of the point
  // nearest the joint), at its own height y = 7 mm, 2 mm above MC2's end.
  const pugi::xml_node back = p.axes[0], side = p.axes[1];
  EXPECT_NEAR(at(back, "y1"), at(back, "y2"), 0.11);
  EXPECT_NEAR(std::abs(at(back, "x2") - at(back, "x1")) / scale, 24, 0.3);
  // (The outline is the voxels' pixels: it reaches up to a pixel, 0.5 mm, beyond the last
  // voxel centre, as the voxels' faces do by half a voxel.)
  EXPECT_NEAR((mc2.y0 - at(back, "y1")) / scale, 2.0, 0.75);
  // Centred on the point nearest the joint (x = 0, MC2's edge on the screen), not on the
  // axis point the fit stored (x = 30).
  EXPECT_NEAR(((at(back, "x1") + at(back, "x2")) / 2 - mc2.x1) / scale, 0, 0.75);
  // The axis points at the viewer of the thumb-side view: a line of no length.
  EXPECT_NEAR(at(side, "x1"), at(side, "x2"), 0.11);
  EXPECT_NEAR(at(side, "y1"), at(side, "y2"), 0.11);
  EXPECT_NE(std::string(back.child_value("title")).find("MCP2 1a axis 1"), std::string::npos);
  EXPECT_EQ(svg->find("fill-opacity='0.18'"), std::string::npos);  // no uncertainty, no cone
}

// The 95 % cone is the projection of the cone itself: across the back view (the axis lies in
// it) two wedges 2 L sin(theta) high and 2 L cos(theta) long; in the thumb-side view (the axis
// points at the viewer) a disc of radius L sin(theta).
TEST(HandFigure, ShowsTheAxesUncertaintyWhereTheModelHasIt) {
  ModelKinematics m = Hinge(HandFrame{}, true);
  m.uncertainty[Index(Joint::kMCP2)][0].direction_deg_95 = 20;
  const auto svg = HandFigureSvg(TwoBones({0.5, 0.5, 0.5}), m);
  ASSERT_TRUE(svg.ok());
  EXPECT_NE(svg->find("<circle"), std::string::npos);  // the position radius
  EXPECT_NE(svg->find("95 % within 20.0 deg, 0.5 mm"), std::string::npos);
  Parsed p;
  Parse(*svg, &p);
  const double scale = p.bones[0].second.H() / 40.0;
  std::vector<Box> cones;
  for (pugi::xml_node n : p.doc.child("svg").children("path")) {
    if (std::string(n.attribute("fill-opacity").value()) != "0.18") continue;
    int rings = 0;
    cones.push_back(PathBox(n.attribute("d").value(), &rings));
    EXPECT_EQ(rings, 2);  // the two halves
  }
  ASSERT_EQ(cones.size(), 2u);  // one per view
  const double s = 12 * std::sin(20 * M_PI / 180), c = 12 * std::cos(20 * M_PI / 180);
  EXPECT_NEAR(cones[0].W() / scale, 2 * c, 0.3);
  EXPECT_NEAR(cones[0].H() / scale, 2 * s, 0.3);
  EXPECT_NEAR(cones[1].W() / scale, 2 * s, 0.3);
  EXPECT_NEAR(cones[1].H() / scale, 2 * s, 0.3);
}

// The thumb is on the left of a right hand's back and on the right of a left hand's: MC2
// (at +x, toward the thumb here) sits left of PP2 (at -x) for a right hand, right for a left.
TEST(HandFigure, MirrorsALeftHand) {
  HandFrame right;  // radial +x, distal +y, palmar +z: radial x distal = palmar (a right hand)
  HandFrame left = right;
  left.palmar = -right.palmar;  // the left hand's palm faces the other way
  for (const auto& [frame, mc2_left_of_pp2] : {std::pair{right, true}, std::pair{left, false}}) {
    const auto svg = HandFigureSvg(TwoBones({0.5, 0.5, 0.5}), Hinge(frame, false));
    ASSERT_TRUE(svg.ok());
    Parsed p;
    Parse(*svg, &p);
    ASSERT_EQ(p.bones.size(), 4u);
    EXPECT_EQ(p.bones[0].second.x1 < p.bones[1].second.x1, mc2_left_of_pp2);
  }
}

// A bone of one voxel, and one 5 m long: both drawn, the long one on a raster coarsened to
// at most 2,000 pixels across (bounded memory for a label map of any size).
TEST(HandFigure, DrawsBonesOfAnySize) {
  LabelVolume v;
  v.grid = Grid::AxisAligned({5000, 3, 3}, {1, 1, 1}, {0, 0, 0});
  v.bone_codes.assign(v.grid.VoxelCount(), LabelVolume::CodeOf(Bone::kMC3));
  v.bone_codes[v.grid.Linear(0, 0, 0)] = LabelVolume::CodeOf(Bone::kPD5);
  v.voxel_counts[Index(Bone::kMC3)] = v.grid.VoxelCount() - 1;
  v.voxel_counts[Index(Bone::kPD5)] = 1;
  const auto svg = HandFigureSvg(v, Hinge(HandFrame{}, false));
  ASSERT_TRUE(svg.ok()) << svg.status().ToString();
  Parsed p;
  Parse(*svg, &p);
  ASSERT_EQ(p.bones.size(), 4u);  // both bones in both views
  for (int r : p.rings) EXPECT_EQ(r, 1);
  EXPECT_EQ(p.bones[0].first, "MC3");
  EXPECT_EQ(p.bones[1].first, "PD5");
  // 5 m over 420 px: MC3's outline spans the view; PD5 is a speck at its end.
  EXPECT_GT(p.bones[0].second.W(), 400);
  EXPECT_LT(p.bones[1].second.W(), 2);
}

TEST(HandFigure, RefusesBadOptionsAndAnEmptyLabelMap) {
  HandFigureOptions o;
  std::string why;
  o.pixel_mm = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(HandFigureSvg(TwoBones({1, 1, 1}), Hinge(HandFrame{}, false), o).status().reason(),
            "figure-options-invalid");
  LabelVolume empty = TwoBones({1, 1, 1});
  std::fill(empty.bone_codes.begin(), empty.bone_codes.end(), 0);
  EXPECT_EQ(HandFigureSvg(empty, Hinge(HandFrame{}, false)).status().reason(), "figure-no-bones");
}

}  // namespace
}  // namespace handkin
