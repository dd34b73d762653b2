#include "tests/support/osim_checks.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <zip.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <pugixml.hpp>
#include <sstream>

#include "core/geometry/rotation.h"
#include "core/io/json_geometry.h"
#include "core/io/model_json.h"
#include "core/kinematics/motion_role.h"

namespace handkin::testing {
namespace {

Eigen::Vector3d Vec(const char* text) {
  std::istringstream in(text);
  Eigen::Vector3d v = Eigen::Vector3d::Constant(NAN);
  in >> v.x() >> v.y() >> v.z();
  return v;
}

std::vector<double> Numbers(const char* text) {
  std::istringstream in(text);
  std::vector<double> out;
  for (double v; in >> v;) out.push_back(v);
  return out;
}

RigidTransform Offset(pugi::xml_node frame) {
  const Eigen::Vector3d e = Vec(frame.child_value("orientation"));
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(e.x(), Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(e.y(), Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(e.z(), Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  return {r, Vec(frame.child_value("translation"))};
}

bool IsJoint(std::string_view tag) {
  return tag == "PinJoint" || tag == "WeldJoint" || tag == "CustomJoint";
}

pugi::xml_node FrameNamed(pugi::xml_node joint, const std::string& name) {
  return joint.child("frames").find_child_by_attribute("PhysicalOffsetFrame", "name", name.c_str());
}

// The function of a TransformAxis at the coordinate values.
double AxisValue(pugi::xml_node axis, const std::map<std::string, double>& q) {
  const std::string c = axis.child_value("coordinates");
  if (pugi::xml_node lin = axis.child("LinearFunction")) {
    const std::vector<double> k = Numbers(lin.child_value("coefficients"));
    const auto it = q.find(c);
    return k.at(0) * (it == q.end() ? 0.0 : it->second) + k.at(1);
  }
  return axis.child("Constant").text().as_double(NAN);
}

RigidTransform JointTransform(pugi::xml_node joint, const std::map<std::string, double>& q) {
  const std::string tag = joint.name();
  if (tag == "WeldJoint") return RigidTransform::Identity();
  if (tag == "PinJoint") {
    const std::string c = joint.child("coordinates").child("Coordinate").attribute("name").value();
    const auto it = q.find(c);
    return {Eigen::AngleAxisd(it == q.end() ? 0.0 : it->second, Eigen::Vector3d::UnitZ())
                .toRotationMatrix(),
            Eigen::Vector3d::Zero()};
  }
  RigidTransform x;
  for (pugi::xml_node a : joint.child("SpatialTransform").children("TransformAxis")) {
    const std::string name = a.attribute("name").value();
    const Eigen::Vector3d axis = Vec(a.child_value("axis")).normalized();
    const double v = AxisValue(a, q);
    if (name.rfind("rotation", 0) == 0) {
      x.rotation = x.rotation * Eigen::AngleAxisd(v, axis).toRotationMatrix();
    } else {
      x.translation += v * axis;
    }
  }
  return x;
}

std::string BodyOfPath(const std::string& path) {
  if (path == "/ground") return "ground";
  const std::string prefix = "/bodyset/";
  return path.rfind(prefix, 0) == 0 ? path.substr(prefix.size()) : std::string();
}

}  // namespace

std::vector<std::string> ValidateOsim(const std::string& xml, const std::set<std::string>* files) {
  std::vector<std::string> problems;
  const auto fail = [&](std::string p) { problems.push_back(std::move(p)); };
  pugi::xml_document doc;
  const pugi::xml_parse_result parsed = doc.load_string(xml.c_str());
  if (!parsed) return {fmt::format("not well-formed XML: {}", parsed.description())};
  pugi::xml_node root = doc.child("OpenSimDocument");
  if (!root || std::string(root.attribute("Version").value()) != "40000")
    fail("root is not <OpenSimDocument Version=\"40000\">");
  pugi::xml_node model = root.child("Model");
  if (std::string(model.child_value("length_units")) != "meters") fail("length_units not meters");
  if (!model.child("Ground")) fail("no Ground");

  std::set<std::string> bodies;
  for (pugi::xml_node b : model.child("BodySet").child("objects").children("Body")) {
    const std::string name = b.attribute("name").value();
    if (!bodies.insert(name).second) fail("duplicate body " + name);
    if (!(b.child("mass").text().as_double() > 0)) fail(name + ": mass not positive");
    const std::vector<double> i = Numbers(b.child_value("inertia"));
    if (i.size() != 6) {
      fail(name + ": inertia needs 6 numbers");
    } else {
      Eigen::Matrix3d m;
      m << i[0], i[3], i[4], i[3], i[1], i[5], i[4], i[5], i[2];
      const Eigen::Vector3d p = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(m).eigenvalues();
      if (!(p.minCoeff() > 0) || p(0) + p(1) < p(2) * (1 - 1e-9))
        fail(name + ": inertia not physical");
    }
    for (pugi::xml_node mesh : b.child("attached_geometry").children("Mesh")) {
      if (std::string(mesh.child_value("socket_frame")) != "..") fail(name + ": mesh socket");
      const std::string file = std::string("Geometry/") + mesh.child_value("mesh_file");
      if (files && !files->count(file)) fail(name + ": mesh file missing from bundle: " + file);
    }
  }

  std::set<std::string> joints, coordinates, children;
  std::map<std::string, std::string> parent_of;  // child body -> parent body
  for (pugi::xml_node j : model.child("JointSet").child("objects").children()) {
    const std::string tag = j.name(), name = j.attribute("name").value();
    if (!IsJoint(tag)) {
      fail("unexpected joint element " + tag);
      continue;
    }
    if (!joints.insert(name).second) fail("duplicate joint " + name);
    std::set<std::string> frame_names;
    for (pugi::xml_node f : j.child("frames").children("PhysicalOffsetFrame")) {
      if (!frame_names.insert(f.attribute("name").value()).second) fail(name + ": duplicate frame");
      const std::string body = BodyOfPath(f.child_value("socket_parent"));
      if (body.empty() || (body != "ground" && !bodies.count(body)))
        fail(fmt::format("{}: frame socket {} does not resolve", name,
                         f.child_value("socket_parent")));
      if (!Vec(f.child_value("translation")).allFinite() ||
          !Vec(f.child_value("orientation")).allFinite())
        fail(name + ": frame numbers");
    }
    std::string ends[2];
    int e = 0;
    for (const char* socket : {"socket_parent_frame", "socket_child_frame"}) {
      pugi::xml_node f = FrameNamed(j, j.child_value(socket));
      if (!f) {
        fail(fmt::format("{}: {} does not resolve", name, socket));
      } else {
        ends[e] = BodyOfPath(f.child_value("socket_parent"));
      }
      ++e;
    }
    if (!ends[1].empty()) {
      if (!children.insert(ends[1]).second) fail(ends[1] + " is the child of two joints");
      parent_of[ends[1]] = ends[0];
    }
    std::set<std::string> own, referenced;
    for (pugi::xml_node c : j.child("coordinates").children("Coordinate")) {
      const std::string cn = c.attribute("name").value();
      if (!coordinates.insert(cn).second) fail("duplicate coordinate " + cn);
      own.insert(cn);
      const std::vector<double> r = Numbers(c.child_value("range"));
      if (r.size() != 2 || !(r[0] < r[1]) || r[0] > 0 || r[1] < 0) fail(cn + ": range");
      if (std::string(c.child_value("locked")) != "false") fail(cn + ": locked");
    }
    if (tag == "PinJoint" && own.size() != 1) fail(name + ": a PinJoint has one coordinate");
    if (tag == "CustomJoint") {
      std::vector<Eigen::Vector3d> rot;
      std::vector<std::string> names;
      for (pugi::xml_node a : j.child("SpatialTransform").children("TransformAxis")) {
        names.push_back(a.attribute("name").value());
        const std::string c = a.child_value("coordinates");
        if (!c.empty()) {
          if (!own.count(c)) fail(fmt::format("{}: axis uses unknown coordinate {}", name, c));
          referenced.insert(c);
        }
        if (names.back().rfind("rotation", 0) == 0) rot.push_back(Vec(a.child_value("axis")));
      }
      const std::vector<std::string> expected = {"rotation1",    "rotation2",    "rotation3",
                                                 "translation1", "translation2", "translation3"};
      if (names != expected) fail(name + ": needs the six TransformAxes in order");
      for (size_t a = 0; a < rot.size(); ++a)
        for (size_t b = a + 1; b < rot.size(); ++b)
          if (rot[a].normalized().cross(rot[b].normalized()).norm() <= 1e-5)
            fail(fmt::format("{}: rotation axes {} and {} colinear", name, a + 1, b + 1));
      for (const std::string& c : own)
        if (!referenced.count(c)) fail(fmt::format("{}: coordinate {} drives nothing", name, c));
    }
  }
  // A tree rooted at Ground: every body the child of exactly one joint, reaching ground.
  for (const std::string& b : bodies) {
    std::string at = b;
    for (size_t steps = 0; at != "ground"; ++steps) {
      const auto it = parent_of.find(at);
      if (it == parent_of.end() || steps > bodies.size()) {
        fail(b + " does not reach ground");
        break;
      }
      at = it->second;
    }
  }
  return problems;
}

std::map<std::string, RigidTransform> PoseOsim(const std::string& xml,
                                               const std::map<std::string, double>& q) {
  pugi::xml_document doc;
  doc.load_string(xml.c_str());
  pugi::xml_node model = doc.child("OpenSimDocument").child("Model");
  std::map<std::string, RigidTransform> pose = {{"ground", RigidTransform::Identity()}};
  std::vector<pugi::xml_node> pending;
  for (pugi::xml_node j : model.child("JointSet").child("objects").children()) pending.push_back(j);
  // Joints may come in any order: place those whose parent is placed until none are left.
  for (bool progress = true; progress && !pending.empty();) {
    progress = false;
    for (auto it = pending.begin(); it != pending.end();) {
      pugi::xml_node pf = FrameNamed(*it, it->child_value("socket_parent_frame"));
      pugi::xml_node cf = FrameNamed(*it, it->child_value("socket_child_frame"));
      const std::string parent = BodyOfPath(pf.child_value("socket_parent"));
      const std::string child = BodyOfPath(cf.child_value("socket_parent"));
      if (!pose.count(parent)) {
        ++it;
        continue;
      }
      pose[child] = pose[parent] * Offset(pf) * JointTransform(*it, q) * Offset(cf).Inverse();
      it = pending.erase(it);
      progress = true;
    }
  }
  return pose;
}

std::map<std::string, std::pair<double, double>> OsimCoordinates(const std::string& xml) {
  pugi::xml_document doc;
  doc.load_string(xml.c_str());
  std::map<std::string, std::pair<double, double>> out;
  for (pugi::xpath_node c : doc.select_nodes("//Coordinate")) {
    const std::vector<double> r = Numbers(c.node().child_value("range"));
    out[c.node().attribute("name").value()] = {r.at(0), r.at(1)};
  }
  return out;
}

std::map<std::string, std::string> ReadZip(const std::string& path) {
  int error = 0;
  zip_t* z = zip_open(path.c_str(), ZIP_RDONLY, &error);
  EXPECT_NE(z, nullptr);
  std::map<std::string, std::string> out;
  if (!z) return out;
  for (zip_int64_t i = 0; i < zip_get_num_entries(z, 0); ++i) {
    zip_stat_t st;
    zip_stat_index(z, i, 0, &st);
    std::string bytes(st.size, '\0');
    zip_file_t* f = zip_fopen_index(z, i, 0);
    if (st.size) {
      EXPECT_EQ(zip_fread(f, bytes.data(), st.size), static_cast<zip_int64_t>(st.size));
    }
    zip_fclose(f);
    out[st.name] = std::move(bytes);
  }
  zip_close(z);
  return out;
}

StatusOr<ModelKinematics> KinematicsFromJson(const nlohmann::json& model) {
  HANDKIN_ASSIGN_OR_RETURN(const Model m, ModelFromJson(model));
  return KinematicsOf(m);
}

StatusOr<std::string> OsimXmlOf(const nlohmann::json& model, const OsimModelOptions& options) {
  HANDKIN_ASSIGN_OR_RETURN(const ModelKinematics k, KinematicsFromJson(model));
  return OsimModelXml(k, options);
}

nlohmann::json TruthModelJson(const PhantomTruth& truth) {
  nlohmann::json joints = nlohmann::json::array();
  for (const JointTruth& t : truth.joints) {
    const JointInfo& info = InfoOf(t.joint);
    nlohmann::json axes = nlohmann::json::array(), coordinates = nlohmann::json::array();
    for (const JointAxis& a : t.axes.axes)
      axes.push_back({{"direction", ToJson(a.direction)}, {"point_mm", ToJson(a.point)}});
    for (size_t k = 0; k < t.roles.size(); ++k) {
      coordinates.push_back({{"name", fmt::format("{}_{}", info.name, NameOf(t.roles[k]))},
                             {"role", std::string(NameOf(t.roles[k]))},
                             {"range_deg", {RadToDeg(t.range[k][0]), RadToDeg(t.range[k][1])}}});
    }
    joints.push_back({{"name", std::string(info.name)},
                      {"fitted", true},
                      {"type", std::string(NameOf(t.axes.type))},
                      {"axes", axes},
                      {"coupling", t.axes.coupling},
                      {"coordinates", coordinates}});
  }
  nlohmann::json bones = nlohmann::json::array();
  for (const BoneInfo& b : AllBones())
    bones.push_back(
        {{"name", std::string(b.name)}, {"centroid_mm", ToJson(truth.centroids[Index(b.bone)])}});
  return {{"joints", joints}, {"bones", bones}};
}

}  // namespace handkin::testing
