// The phantom's ground-truth kinematic model: anatomical axes for every joint, every one of
// the eight joint types, and forward kinematics that moves bones the way joints move.
#include "core/phantom/hand_model.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/geometry/rotation.h"
#include "core/util/thread_pool.h"

namespace handkin {
namespace {

// Coarse distance fields keep these tests fast; the geometry does not depend on them.
HandModel BuildModel(
    const std::array<JointType, kJointCount>& types = HandModelOptions::IntermediateStructure()) {
  ThreadPool pool(2);
  HandModelOptions options;
  options.sdf_spacing_mm = 0.6;
  options.types = types;
  auto model = HandModel::Build(options, pool);
  EXPECT_TRUE(model.ok()) << model.status().ToString();
  return std::move(*model);
}

const HandModel& DefaultModel() {
  static const HandModel model = BuildModel();
  return model;
}

// Distance between two lines (point, unit direction).
double LineDistance(const JointAxis& a, const JointAxis& b) {
  const Eigen::Vector3d n = a.direction.cross(b.direction);
  if (n.norm() < 1e-9) return (b.point - a.point).cross(a.direction).norm();
  return std::abs((b.point - a.point).dot(n.normalized()));
}

TEST(HandModel, BonesHaveTheirMeshesVolumesAndDistanceFields) {
  const HandModel& m = DefaultModel();
  for (const auto& b : AllBones()) {
    const BoneShape& s = m.bone(b.bone);
    EXPECT_GT(s.volume_mm3, 100.0) << b.name;  // a distal phalanx is ~0.2 cm^3
    EXPECT_LT(s.volume_mm3, 15000.0) << b.name;
    // The distance field's inside is the mesh's solid, to the grid's resolution (PD5's mesh
    // has a patch facing inward, so its divergence-theorem volume is wrong: skipped).
    if (b.bone != Bone::kPD5) {
      EXPECT_NEAR(s.volume_mm3 / s.mesh.SignedVolume(), 1.0, 0.12) << b.name;
    }
    EXPECT_LT(s.sdf.Sample(s.centroid), -0.5) << b.name;
    EXPECT_GT(s.sdf.Sample(s.centroid + 30.0 * Eigen::Vector3d::UnitX()), 0.0) << b.name;
    EXPECT_GT(s.length_mm, 10.0) << b.name;
  }
  // Metacarpals are longer than proximal phalanges, which are longer than middle ones.
  EXPECT_GT(m.bone(Bone::kMC3).length_mm, m.bone(Bone::kPP3).length_mm);
  EXPECT_GT(m.bone(Bone::kPP3).length_mm, m.bone(Bone::kPM3).length_mm);
}

TEST(HandModel, TheHandFrameIsARightHandsWithTheThumbRadial) {
  const HandFrame& f = DefaultModel().frame();
  EXPECT_NEAR(f.distal.norm(), 1.0, 1e-9);
  EXPECT_NEAR(f.distal.dot(f.palmar), 0.0, 1e-9);
  EXPECT_NEAR(f.radial.dot(f.distal.cross(f.palmar)), 1.0, 1e-9);
  const HandModel& m = DefaultModel();
  EXPECT_GT((m.bone(Bone::kMC2).centroid - m.bone(Bone::kMC5).centroid).dot(f.radial), 20.0);
  EXPECT_GT((m.bone(Bone::kPD3).centroid - m.bone(Bone::kMC3).centroid).dot(f.distal), 60.0);
}

TEST(HandModel, DefaultIsThePapersIntermediateStructure) {
  const HandModel& m = DefaultModel();
  for (const auto& j : AllJoints()) {
    const JointType expected = j.kind == JointKind::kMCP   ? JointType::k2oia
                               : j.kind == JointKind::kCMC ? JointType::k2ona
                                                           : JointType::k1a;
    EXPECT_EQ(m.joint(j.joint).axes.type, expected) << j.name;
  }
  // CMC1's axes do not meet: one lies in the trapezium, one in the base of MC1.
  const auto& cmc = m.joint(Joint::kCMC1).axes.axes;
  EXPECT_NEAR(LineDistance(cmc[0], cmc[1]), 9.0, 0.5);
}

TEST(HandModel, AxesLieAcrossTheBoneThroughTheHeadOfTheProximalBone) {
  const HandModel& m = DefaultModel();
  for (const auto& j : AllJoints()) {
    if (j.kind == JointKind::kCMC || j.kind == JointKind::kIMC) continue;
    const BoneShape& parent = m.bone(j.parent);
    const JointAxis& flexion = m.joint(j.joint).axes.axes[0];
    EXPECT_NEAR(flexion.direction.norm(), 1.0, 1e-12);
    EXPECT_LT(std::abs(flexion.direction.dot(parent.long_axis)), 0.05) << j.name << " runs across";
    // Within the head: behind the tip by less than a third of the bone, inside the bone.
    const double behind_tip = (parent.distal_end - flexion.point).dot(parent.long_axis);
    EXPECT_GT(behind_tip, 0.0) << j.name;
    EXPECT_LT(behind_tip, parent.length_mm / 3) << j.name;
    EXPECT_LT(parent.sdf.Sample(flexion.point), 0.0) << j.name << " axis passes through the head";
  }
}

TEST(HandModel, PositiveFlexionIsPalmarAndPositiveAbductionRadial) {
  const HandModel& m = DefaultModel();
  for (int finger = 2; finger <= 5; ++finger) {
    const Joint mcp = *JointFromName("MCP" + std::to_string(finger));
    const Bone pp = InfoOf(mcp).child;
    JointCoordinates q = m.ZeroCoordinates();
    const auto rest = m.BonePoses(RigidTransform::Identity(), q);
    q[Index(mcp)] = {DegToRad(40), 0.0};
    const auto flexed = m.BonePoses(RigidTransform::Identity(), q);
    const Eigen::Vector3d tip = m.bone(pp).distal_end;
    EXPECT_GT((flexed[Index(pp)] * tip - rest[Index(pp)] * tip).dot(m.frame().palmar), 10.0);
    q[Index(mcp)] = {0.0, DegToRad(20)};
    const auto abducted = m.BonePoses(RigidTransform::Identity(), q);
    EXPECT_GT((abducted[Index(pp)] * tip - rest[Index(pp)] * tip).dot(m.frame().radial), 5.0);
  }
}

TEST(HandModel, ForwardKinematicsChainsJointsFromTheRoot) {
  const HandModel& m = DefaultModel();
  JointCoordinates q = m.ZeroCoordinates();
  const RigidTransform root{Rot(Eigen::Vector3d(0, 0, 1), 0.1), Eigen::Vector3d(1, 2, 3)};
  auto poses = m.BonePoses(root, q);
  for (const auto& b : AllBones()) {
    // All coordinates zero: every bone moves with the root.
    EXPECT_LT(AngDist(poses[Index(b.bone)].rotation, root.rotation), 1e-12) << b.name;
  }
  q[Index(Joint::kPIP3)] = {DegToRad(50)};
  poses = m.BonePoses(root, q);
  // PIP3 moves PM3 and PD3 but not PP3, each 50 degrees relative to PP3.
  EXPECT_LT(AngDist(poses[Index(Bone::kPP3)].rotation, root.rotation), 1e-12);
  EXPECT_NEAR(
      RadToDeg(AngDist(poses[Index(Bone::kPM3)].rotation, poses[Index(Bone::kPP3)].rotation)), 50,
      1e-9);
  EXPECT_NEAR(
      RadToDeg(AngDist(poses[Index(Bone::kPD3)].rotation, poses[Index(Bone::kPP3)].rotation)), 50,
      1e-9);
  // The axis points stay put: the joint centre on PP3 is carried only by the root.
  const Eigen::Vector3d c = m.joint(Joint::kPIP3).axes.axes[0].point;
  EXPECT_LT((poses[Index(Bone::kPM3)] * c - root * c).norm(), 1e-9);
}

class EveryJointType : public ::testing::TestWithParam<JointType> {};

TEST_P(EveryJointType, CanBeGeneratedForEveryJoint) {
  std::array<JointType, kJointCount> types;
  types.fill(GetParam());
  const HandModel m = BuildModel(types);
  const JointTypeInfo& info = InfoOf(GetParam());
  for (const auto& j : AllJoints()) {
    const JointTruth& t = m.joint(j.joint);
    ASSERT_EQ(static_cast<int>(t.axes.axes.size()), info.axes) << j.name;
    ASSERT_EQ(static_cast<int>(t.roles.size()), info.dof) << j.name;
    ASSERT_EQ(t.range.size(), t.roles.size());
    for (size_t a = 0; a < t.axes.axes.size(); ++a) {
      for (size_t b = a + 1; b < t.axes.axes.size(); ++b) {
        const JointAxis& x = t.axes.axes[a];
        const JointAxis& y = t.axes.axes[b];
        const double cosine = std::abs(x.direction.dot(y.direction));
        if (info.orthogonal) {
          EXPECT_LT(cosine, 1e-9) << j.name;
        } else if (!info.coupled) {
          EXPECT_GT(cosine, 0.2) << j.name << " oblique";
        }
        if (info.intersecting) {
          EXPECT_LT(LineDistance(x, y), 1e-9) << j.name;
        } else {
          EXPECT_GT(LineDistance(x, y), 1.5) << j.name << " axes " << a << "," << b;
        }
      }
    }
    if (info.coupled) {
      EXPECT_NE(t.axes.coupling, 0.0);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllEight, EveryJointType,
                         ::testing::Values(JointType::k1a, JointType::k2cia, JointType::k2oia,
                                           JointType::k2ia, JointType::k2ona, JointType::k2na,
                                           JointType::k3oia, JointType::k3ona),
                         [](const auto& p) {
                           return std::string("t") + std::string(NameOf(p.param));
                         });

}  // namespace
}  // namespace handkin
