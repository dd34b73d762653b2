// The .osim document as a specification: it passes the structural checks OpenSim would
// trip over, its coordinates carry the fitted ranges in radians, and - composed the way
// OpenSim composes frames and joints - it moves every bone exactly as handkin's forward
// kinematics does, for every joint type.
#include "core/export/osim_model.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <iostream>
#include <nlohmann/json.hpp>
#include <pugixml.hpp>
#include <random>

#include "core/geometry/rotation.h"
#include "core/io/json_geometry.h"
#include "core/kinematics/forward_kinematics.h"
#include "tests/support/osim_checks.h"

namespace handkin {
namespace {

using testing::OsimCoordinates;
using testing::PoseOsim;
using testing::ValidateOsim;

Eigen::Matrix3d RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n;
  return Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
}

Eigen::Vector3d RandomVector(std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  return {u(rng), u(rng), u(rng)};
}

// Joint types cycle through all eight over the 18 joints; `unfitted` is left unfitted. Axes
// obey their type's constraints (orthogonal or oblique, meeting or not).
nlohmann::json RandomModel(uint32_t seed, std::optional<Joint> unfitted = Joint::kDIP5) {
  std::mt19937 rng(seed);
  const Eigen::Matrix3d frame = RandomRotation(rng);
  nlohmann::json joints = nlohmann::json::array(), bones = nlohmann::json::array();
  for (const BoneInfo& b : AllBones())
    bones.push_back(
        {{"name", std::string(b.name)}, {"centroid_mm", ToJson(RandomVector(rng, 60))}});
  for (int j = 0; j < kJointCount; ++j) {
    const Joint joint = static_cast<Joint>(j);
    const JointType type = static_cast<JointType>(j % kJointTypeCount);
    const JointTypeInfo& info = InfoOf(type);
    nlohmann::json out = {{"name", std::string(NameOf(joint))}, {"fitted", joint != unfitted}};
    const Eigen::Matrix3d r = RandomRotation(rng);
    const Eigen::Vector3d p = RandomVector(rng, 50);
    nlohmann::json axes = nlohmann::json::array(), coordinates = nlohmann::json::array();
    for (int k = 0; k < info.axes; ++k) {
      Eigen::Vector3d d = r.col(k);
      if (!info.orthogonal && k > 0) d = (d + 0.6 * r.col(0)).normalized();  // oblique
      const Eigen::Vector3d point =
          info.intersecting ? p : Eigen::Vector3d(p + RandomVector(rng, 8));
      axes.push_back({{"direction", ToJson(d)}, {"point_mm", ToJson(point)}});
    }
    for (int k = 0; k < info.dof; ++k) {
      coordinates.push_back({{"name", fmt::format("{}_c{}", NameOf(joint), k)},
                             {"role", "flexion"},
                             {"range_deg", {-20.0 - k, 70.0 + k}}});
    }
    out.update({{"type", std::string(info.name)},
                {"axes", axes},
                {"coupling", info.coupled ? nlohmann::json(0.35) : nlohmann::json(nullptr)},
                {"coordinates", coordinates}});
    joints.push_back(out);
  }
  return {{"joints", joints},
          {"bones", bones},
          {"frame",
           {{"radial", ToJson(Eigen::Vector3d(frame.col(0)))},
            {"distal", ToJson(Eigen::Vector3d(frame.col(1)))},
            {"palmar", ToJson(Eigen::Vector3d(frame.col(2)))}}}};
}

std::string Xml(const nlohmann::json& model) {
  auto xml = testing::OsimXmlOf(model, {});
  EXPECT_TRUE(xml.ok()) << xml.status().ToString();
  return xml.ok() ? *xml : std::string();
}

TEST(OsimModel, PassesTheStructuralChecks) {
  for (uint32_t seed : {1u, 2u, 3u}) {
    const std::vector<std::string> problems = ValidateOsim(Xml(RandomModel(seed)), nullptr);
    EXPECT_TRUE(problems.empty()) << ::testing::PrintToString(problems);
  }
}

TEST(OsimModel, TheValidatorCatchesBrokenDocuments) {
  const std::string good = Xml(RandomModel(1));
  const auto broken = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return ValidateOsim(s.replace(at, from.size(), to), nullptr);
  };
  EXPECT_FALSE(broken("<socket_parent>/bodyset/PP2</socket_parent>",
                      "<socket_parent>/bodyset/PX2</socket_parent>")
                   .empty());
  EXPECT_FALSE(broken("<Body name=\"PM3\">", "<Body name=\"PP3\">").empty());  // duplicate
  EXPECT_FALSE(broken("<locked>false</locked>", "<locked>true</locked>").empty());
  EXPECT_FALSE(broken("</OpenSimDocument>", "").empty());  // not well-formed
  EXPECT_FALSE(
      broken("<TransformAxis name=\"rotation3\">", "<TransformAxis name=\"rot3\">").empty());
}

// Every bone, composed as OpenSim does, against ForwardKinematics: Ground is MC2's body frame
// (origin at MC2's centroid, x radial, y distal, z = x cross y), each body's frame the same
// axes at its own centroid.
TEST(OsimModel, MovesLikeTheFittedModelForEveryJointType) {
  for (uint32_t seed : {1u, 2u}) {
    const nlohmann::json model = RandomModel(seed);
    const std::string xml = Xml(model);
    const ModelKinematics k = testing::KinematicsFromJson(model).value();
    Eigen::Matrix3d axes;
    axes.col(0) = k.frame.radial;
    axes.col(1) = k.frame.distal;
    axes.col(2) = k.frame.radial.cross(k.frame.distal);
    const auto body_frame = [&](Bone b) { return RigidTransform{axes, k.centroids[Index(b)]}; };
    const RigidTransform ground = body_frame(kRootBone);
    std::mt19937 rng(seed + 100);
    std::uniform_real_distribution<double> angle(-1.5, 1.5);
    double worst_rad = 0, worst_m = 0;
    for (int trial = 0; trial < 100; ++trial) {
      JointCoordinates q;
      std::map<std::string, double> named;
      for (int j = 0; j < kJointCount; ++j) q[j].assign(InfoOf(k.axes[j].type).dof, 0.0);
      for (const auto& [name, where] : k.coordinates) {
        const double v = angle(rng);
        q[Index(where.first)][where.second] = v;
        named[name] = v;
      }
      const auto fk = ForwardKinematics(k.axes, RigidTransform::Identity(), q);
      const auto os = PoseOsim(xml, named);
      for (const BoneInfo& b : AllBones()) {
        ASSERT_TRUE(os.count(std::string(b.name))) << b.name;
        RigidTransform expected = ground.Inverse() * fk[Index(b.bone)] * body_frame(b.bone);
        expected.translation *= 1e-3;
        const RigidTransform& got = os.at(std::string(b.name));
        worst_rad =
            std::max(worst_rad, RotationAngle(expected.rotation.transpose() * got.rotation));
        worst_m = std::max(worst_m, (expected.translation - got.translation).norm());
      }
    }
    std::cout << "seed " << seed << ": worst " << worst_rad << " rad, " << worst_m << " m\n";
    EXPECT_LT(worst_rad, 1e-6) << "seed " << seed;
    EXPECT_LT(worst_m, 1e-6) << "seed " << seed;
  }
}

TEST(OsimModel, HingesArePinJointsAndAxesThatDoNotMeetGetLinkBodies) {
  const std::string xml = Xml(RandomModel(1, std::nullopt));
  size_t pins = 0, links = 0, customs = 0;
  for (size_t at = 0; (at = xml.find("<PinJoint ", at)) != std::string::npos; ++at) ++pins;
  for (size_t at = 0; (at = xml.find("_link", at)) != std::string::npos; ++at) ++links;
  for (size_t at = 0; (at = xml.find("<CustomJoint ", at)) != std::string::npos; ++at) ++customs;
  int expect_pins = 0, expect_links = 0, expect_customs = 0;
  for (int j = 0; j < kJointCount; ++j) {
    const JointTypeInfo& t = InfoOf(static_cast<JointType>(j % kJointTypeCount));
    if (t.type == JointType::k1a) {
      ++expect_pins;
    } else if (t.intersecting) {
      ++expect_customs;
    } else {
      expect_customs += t.axes;
      expect_links += t.axes - 1;
    }
  }
  EXPECT_EQ(pins, static_cast<size_t>(expect_pins));
  EXPECT_EQ(customs, static_cast<size_t>(expect_customs));
  // Each link is named as a body, and as parent and child offset frames and sockets.
  EXPECT_GT(links, static_cast<size_t>(expect_links));
  EXPECT_NE(xml.find("MC2_ground"), std::string::npos);
}

TEST(OsimModel, CoordinatesCarryTheFittedRangesInRadiansUnlocked) {
  const nlohmann::json model = RandomModel(4);
  const auto coordinates = OsimCoordinates(Xml(model));
  size_t expected = 0;
  for (const auto& j : model["joints"]) {
    if (!j["fitted"].get<bool>()) continue;
    for (const auto& c : j["coordinates"]) {
      ++expected;
      const auto it = coordinates.find(c["name"].get<std::string>());
      ASSERT_NE(it, coordinates.end()) << c["name"];
      EXPECT_NEAR(it->second.first, DegToRad(c["range_deg"][0].get<double>()), 1e-12);
      EXPECT_NEAR(it->second.second, DegToRad(c["range_deg"][1].get<double>()), 1e-12);
    }
  }
  EXPECT_EQ(coordinates.size(), expected);
}

TEST(OsimModel, MassPropertiesGoIntoTheBodyFrame) {
  const nlohmann::json model = RandomModel(5);
  const ModelKinematics k = testing::KinematicsFromJson(model).value();
  OsimModelOptions options;
  MassProperties m;
  m.mass_kg = 0.004;
  m.centroid_mm = k.centroids[Index(Bone::kPP3)] + 2.0 * k.frame.distal;
  m.inertia_kg_mm2 = Eigen::Vector3d(3, 1, 2).asDiagonal();
  options.bodies[Index(Bone::kPP3)].mass = m;
  const std::string xml = testing::OsimXmlOf(model, options).value();
  const size_t body = xml.find("<Body name=\"PP3\">");
  ASSERT_NE(body, std::string::npos);
  const std::string pp3 = xml.substr(body, xml.find("</Body>", body) - body);
  EXPECT_NE(pp3.find("<mass>0.0040000000000000001</mass>"), std::string::npos) << pp3;
  // 2 mm distal is +y in the body frame: 0.002 m.
  EXPECT_NE(pp3.find(" 0.002"), std::string::npos) << pp3;
  EXPECT_TRUE(ValidateOsim(xml, nullptr).empty());
}

// A lab that scanned one finger: no MC2, so its metacarpal is welded to Ground.
TEST(OsimModel, AFingerOnItsOwnHangsFromGround) {
  nlohmann::json model = RandomModel(6);
  nlohmann::json bones = nlohmann::json::array();
  for (const auto& b : model["bones"])
    if (b["name"].get<std::string>().back() == '3') bones.push_back(b);
  model["bones"] = bones;
  const std::string xml = Xml(model);
  EXPECT_TRUE(ValidateOsim(xml, nullptr).empty())
      << ::testing::PrintToString(ValidateOsim(xml, nullptr));
  EXPECT_NE(xml.find("MC3_ground"), std::string::npos);
  EXPECT_EQ(xml.find("<Body name=\"MC2\">"), std::string::npos);
  const auto pose = PoseOsim(xml, {});
  EXPECT_EQ(pose.size(), 5u);  // ground, MC3, PP3, PM3, PD3 (+ links, if any)
  EXPECT_LT(pose.at("MC3").translation.norm(), 1e-12);  // Ground is MC3's frame
}

TEST(OsimModel, RefusesParallelAxesOpenSimCannotLoad) {
  nlohmann::json model = RandomModel(1);
  for (auto& j : model["joints"]) {
    if (j["type"] != "2ia") continue;  // two oblique intersecting axes: make them parallel
    j["axes"][1]["direction"] = j["axes"][0]["direction"];
    break;
  }
  const auto xml = testing::OsimXmlOf(model, {});
  EXPECT_EQ(xml.status().reason(), "model-degenerate");
  EXPECT_NE(xml.status().message().find("parallel"), std::string::npos);
}

TEST(OsimModel, NotesThePosturesAFitLeftOutInWellFormedXml) {
  nlohmann::json model = RandomModel(1);
  // A pose file's posture name is anyone's text: "--" and control characters included.
  model["joints"][8]["left_out"] = {{{"posture", "p--7\u0001-"},
                                     {"rot_deg", 21.5},
                                     {"trans_mm", 0.5},
                                     {"reason", "rotation 21.5 deg > 5 x median 0.80 deg (1a)"}}};
  const std::string xml = Xml(model);
  pugi::xml_document doc;
  ASSERT_TRUE(doc.load_string(xml.c_str(), pugi::parse_default | pugi::parse_comments));
  bool noted = false;
  for (const pugi::xpath_node& n : doc.select_nodes("//comment()")) {
    const std::string text = n.node().value();
    if (text.find("left out") != std::string::npos) {
      noted = text.find("21.5 deg") != std::string::npos && text.find('\x01') == std::string::npos;
    }
  }
  EXPECT_TRUE(noted) << xml.substr(0, 2000);
  EXPECT_TRUE(ValidateOsim(xml, nullptr).empty());
}

TEST(OsimModel, RefusesAModelOfAnotherShape) {
  EXPECT_FALSE(testing::OsimXmlOf(nlohmann::json::object(), {}).ok());
  nlohmann::json model = RandomModel(1);
  model["bones"] = nlohmann::json::array();
  EXPECT_EQ(testing::OsimXmlOf(model, {}).status().reason(), "model-invalid");
}

}  // namespace
}  // namespace handkin
