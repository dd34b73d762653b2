#include "core/export/osim_model.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <pugixml.hpp>
#include <sstream>
#include <vector>

#include "core/geometry/rotation.h"

namespace handkin {
namespace {

constexpr double kMetresPerMm = 1e-3;
// Link bodies between the joints of non-intersecting types: light against a phalanx (~1 g)
// but positive, as Simbody requires.
constexpr double kLinkMassKg = 1e-5;
constexpr double kLinkInertiaKgM2 = 1e-11;
constexpr double kPlaceholderMassKg = 1e-3;
constexpr double kPlaceholderInertiaKgM2 = 1e-8;
constexpr double kMinRangeDeg = 2.0;

std::string Num(double v) {
  return fmt::format("{:.17g}", v);
}

std::string Vec(const Eigen::Vector3d& v) {
  return fmt::format("{} {} {}", Num(v.x()), Num(v.y()), Num(v.z()));
}

Eigen::Matrix3d HandAxes(const HandFrame& f) {
  Eigen::Matrix3d r;
  r.col(0) = f.radial.normalized();
  r.col(1) = f.distal.normalized();
  r.col(2) = r.col(0).cross(r.col(1)).normalized();
  // Re-orthogonalise: a stored frame has 17 digits, not exact orthogonality.
  r.col(1) = r.col(2).cross(r.col(0));
  return r;
}

// Any unit vector perpendicular to `a`.
Eigen::Vector3d Perpendicular(const Eigen::Vector3d& a) {
  const Eigen::Vector3d trial =
      std::abs(a.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return a.cross(trial).normalized();
}

// The three rotation slots of a CustomJoint: the used axes as given, then non-colinear fill.
std::array<Eigen::Vector3d, 3> RotationSlots(const std::vector<Eigen::Vector3d>& used) {
  std::array<Eigen::Vector3d, 3> slots;
  for (size_t k = 0; k < used.size(); ++k) slots[k] = used[k].normalized();
  if (used.size() == 1) {
    slots[1] = Perpendicular(slots[0]);
    slots[2] = slots[0].cross(slots[1]).normalized();
  } else if (used.size() == 2) {
    slots[2] = slots[0].cross(slots[1]).normalized();
  }
  return slots;
}

// A frame whose Z axis is `z` (PinJoint) and whose X axis is as near `x_hint` as allows.
Eigen::Matrix3d FrameWithZ(const Eigen::Vector3d& z, const Eigen::Vector3d& x_hint) {
  Eigen::Matrix3d r;
  r.col(2) = z.normalized();
  Eigen::Vector3d x = x_hint - x_hint.dot(r.col(2)) * r.col(2);
  if (x.norm() < 1e-6) x = Perpendicular(r.col(2));
  r.col(0) = x.normalized();
  r.col(1) = r.col(2).cross(r.col(0));
  return r;
}

// Ground's frame in the scanner frame (mm): MC2's body frame, else the first bone's.
RigidTransform GroundFrame(const ModelKinematics& model) {
  if (model.has_centroid[Index(kRootBone)]) return OsimBodyFrame(model, kRootBone);
  for (const BoneInfo& b : AllBones())
    if (model.has_centroid[Index(b.bone)]) return OsimBodyFrame(model, b.bone);
  return OsimBodyFrame(model, kRootBone);
}

class OsimWriter {
 public:
  OsimWriter(const ModelKinematics& model, const OsimModelOptions& options)
      : model_(model), options_(options), axes_(HandAxes(model.frame)) {}

  std::string Write() {
    pugi::xml_node decl = doc_.append_child(pugi::node_declaration);
    decl.append_attribute("version") = "1.0";
    decl.append_attribute("encoding") = "UTF-8";
    pugi::xml_node root = doc_.append_child("OpenSimDocument");
    root.append_attribute("Version") = "40000";
    pugi::xml_node m = root.append_child("Model");
    m.append_attribute("name") = options_.name.c_str();
    Text(m, "credits", options_.credits);
    Text(m, "publications",
         "G. Stillfried, U. Hillenbrand, M. Settles, P. van der Smagt: MRI-based skeletal hand "
         "movement model. In: The Human Hand as an Inspiration for Robot Hand Development, "
         "Springer STAR, 2014.");
    Text(m, "length_units", "meters");
    Text(m, "force_units", "N");
    Text(m, "gravity", "0 -9.8066499999999994 0");
    m.append_child("Ground").append_attribute("name") = "ground";
    bodies_ = m.append_child("BodySet");
    bodies_.append_attribute("name") = "bodyset";
    bodies_ = bodies_.append_child("objects");
    joints_ = m.append_child("JointSet");
    joints_.append_attribute("name") = "jointset";
    joints_ = joints_.append_child("objects");

    included_.fill(false);
    // Bones whose parent bone is not in the model (MC2 above all; the first bone of a finger
    // scanned on its own) are welded to Ground where they are in the reference posture.
    const RigidTransform ground = GroundFrame(model_);
    for (const BoneInfo& b : AllBones()) {
      const auto up = ParentJointOf(b.bone);
      if (!model_.has_centroid[Index(b.bone)] ||
          (up && model_.has_centroid[Index(InfoOf(*up).parent)]))
        continue;
      AddBone(b.bone);
      AddWeld(fmt::format("{}_ground", b.name), "/ground", ground, BodyPath(b.bone),
              BodyFrame(b.bone));
    }
    for (Joint j : JointsInTreeOrder()) {
      const JointInfo& info = InfoOf(j);
      if (!included_[Index(info.parent)] || !model_.has_centroid[Index(info.child)]) continue;
      AddBone(info.child);
      AddJoint(j);
    }
    std::ostringstream out;
    doc_.save(out, "  ", pugi::format_default, pugi::encoding_utf8);
    return out.str();
  }

 private:
  static void Text(pugi::xml_node parent, const char* name, const std::string& text) {
    parent.append_child(name).text().set(text.c_str());
  }

  static std::string BodyPath(Bone b) { return fmt::format("/bodyset/{}", NameOf(b)); }

  RigidTransform BodyFrame(Bone b) const { return OsimBodyFrame(model_, b); }

  void AddBone(Bone b) {
    included_[Index(b)] = true;
    const OsimBodyInput& in = options_.bodies[Index(b)];
    pugi::xml_node body = bodies_.append_child("Body");
    body.append_attribute("name") = std::string(NameOf(b)).c_str();
    if (!in.mesh_file.empty()) {
      pugi::xml_node mesh = body.append_child("attached_geometry").append_child("Mesh");
      mesh.append_attribute("name") = fmt::format("{}_geom", NameOf(b)).c_str();
      Text(mesh, "socket_frame", "..");
      Text(mesh, "scale_factors", "1 1 1");
      pugi::xml_node look = mesh.append_child("Appearance");
      Text(look, "opacity", "1");
      Text(look, "color", "0.93 0.89 0.80");
      Text(mesh, "mesh_file", in.mesh_file);
    }
    if (in.mass && in.mass->mass_kg > 0) {
      // Mass properties come in the scanner frame (mm); the body's axes are the hand frame's.
      const RigidTransform frame = BodyFrame(b);
      const Eigen::Vector3d com =
          frame.rotation.transpose() * (in.mass->centroid_mm - frame.translation);
      const Eigen::Matrix3d inertia =
          frame.rotation.transpose() * in.mass->inertia_kg_mm2 * frame.rotation * 1e-6;
      Text(body, "mass", Num(in.mass->mass_kg));
      Text(body, "mass_center", Vec(com * kMetresPerMm));
      Text(body, "inertia",
           fmt::format("{} {} {} {} {} {}", Num(inertia(0, 0)), Num(inertia(1, 1)),
                       Num(inertia(2, 2)), Num(inertia(0, 1)), Num(inertia(0, 2)),
                       Num(inertia(1, 2))));
    } else {
      body.append_child(pugi::node_comment)
          .set_value(" no voxels of this bone in the reference segmentation: placeholder mass ");
      Text(body, "mass", Num(kPlaceholderMassKg));
      Text(body, "mass_center", "0 0 0");
      Text(body, "inertia", fmt::format("{0} {0} {0} 0 0 0", Num(kPlaceholderInertiaKgM2)));
    }
  }

  void AddLink(const std::string& name) {
    pugi::xml_node body = bodies_.append_child("Body");
    body.append_attribute("name") = name.c_str();
    body.append_child(pugi::node_comment)
        .set_value(" a link between two axes that do not meet; its frame is the next axis's ");
    Text(body, "mass", Num(kLinkMassKg));
    Text(body, "mass_center", "0 0 0");
    Text(body, "inertia", fmt::format("{0} {0} {0} 0 0 0", Num(kLinkInertiaKgM2)));
  }

  // <frames> with the parent and child offsets; the frame `at` is in the scanner frame (mm),
  // the bodies' frames likewise.
  static void AddFrames(pugi::xml_node joint, const std::string& parent_path,
                        const RigidTransform& parent_frame, const std::string& child_path,
                        const RigidTransform& child_frame, const RigidTransform& at) {
    const std::string parent_name = fmt::format("{}_offset", LastName(parent_path));
    const std::string child_name = fmt::format("{}_offset", LastName(child_path));
    Text(joint, "socket_parent_frame", parent_name);
    Text(joint, "socket_child_frame", child_name);
    pugi::xml_node frames = joint.append_child("frames");
    AddOffset(frames, parent_name, parent_path, parent_frame.Inverse() * at);
    AddOffset(frames, child_name, child_path, child_frame.Inverse() * at);
  }

  static std::string LastName(const std::string& path) {
    return path.substr(path.find_last_of('/') + 1);
  }

  static void AddOffset(pugi::xml_node frames, const std::string& name, const std::string& parent,
                        const RigidTransform& offset_mm) {
    pugi::xml_node f = frames.append_child("PhysicalOffsetFrame");
    f.append_attribute("name") = name.c_str();
    Text(f, "socket_parent", parent);
    Text(f, "translation", Vec(offset_mm.translation * kMetresPerMm));
    // X-Y-Z body-fixed Euler angles: R = Rx(a) Ry(b) Rz(c), Eigen's eulerAngles(0, 1, 2).
    // Round-off (1e-17 rad) written as 0, so frames without a turn read as "0 0 0".
    Eigen::Vector3d euler = offset_mm.rotation.eulerAngles(0, 1, 2);
    for (double& a : euler) a = std::abs(a) < 1e-14 ? 0.0 : a;
    Text(f, "orientation", Vec(euler));
  }

  void AddCoordinate(pugi::xml_node coordinates, const Coordinate& c) {
    pugi::xml_node x = coordinates.append_child("Coordinate");
    x.append_attribute("name") = c.name.c_str();
    double lo = c.range_deg[0], hi = c.range_deg[1];
    if (hi - lo < kMinRangeDeg) {
      const double mid = 0.5 * (lo + hi);
      lo = std::min(lo, mid - 0.5 * kMinRangeDeg);
      hi = std::max(hi, mid + 0.5 * kMinRangeDeg);
    }
    Text(x, "default_value", "0");
    Text(x, "default_speed_value", "0");
    Text(x, "range", fmt::format("{} {}", Num(DegToRad(lo)), Num(DegToRad(hi))));
    // Unclamped: inverse kinematics on new recordings may go past the scanned postures.
    Text(x, "clamped", "false");
    Text(x, "locked", "false");
  }

  static void AddTransformAxis(pugi::xml_node st, const std::string& name,
                               const Eigen::Vector3d& axis, const std::string& coordinate,
                               double slope) {
    pugi::xml_node t = st.append_child("TransformAxis");
    t.append_attribute("name") = name.c_str();
    Text(t, "coordinates", coordinate);
    Text(t, "axis", Vec(axis));
    if (coordinate.empty()) {
      pugi::xml_node f = t.append_child("Constant");
      f.append_attribute("name") = "function";
      Text(f, "value", "0");
    } else {
      pugi::xml_node f = t.append_child("LinearFunction");
      f.append_attribute("name") = "function";
      Text(f, "coefficients", fmt::format("{} 0", Num(slope)));
    }
  }

  void AddWeld(const std::string& name, const std::string& parent_path,
               const RigidTransform& parent_frame, const std::string& child_path,
               const RigidTransform& child_frame) {
    pugi::xml_node w = joints_.append_child("WeldJoint");
    w.append_attribute("name") = name.c_str();
    AddFrames(w, parent_path, parent_frame, child_path, child_frame, child_frame);
  }

  // One CustomJoint rotating about `axes` (scanner frame) through the origin of `at`.
  void AddCustom(const std::string& name, const std::string& parent_path,
                 const RigidTransform& parent_frame, const std::string& child_path,
                 const RigidTransform& child_frame, const RigidTransform& at,
                 const std::vector<Eigen::Vector3d>& axes, const std::vector<Coordinate>& used,
                 const std::vector<std::pair<int, double>>& drive) {
    pugi::xml_node c = joints_.append_child("CustomJoint");
    c.append_attribute("name") = name.c_str();
    AddFrames(c, parent_path, parent_frame, child_path, child_frame, at);
    pugi::xml_node coordinates = c.append_child("coordinates");
    for (const Coordinate& u : used) AddCoordinate(coordinates, u);
    std::vector<Eigen::Vector3d> local;
    for (const Eigen::Vector3d& a : axes) local.push_back(at.rotation.transpose() * a);
    const auto slots = RotationSlots(local);
    pugi::xml_node st = c.append_child("SpatialTransform");
    for (int k = 0; k < 3; ++k) {
      const bool driven = k < static_cast<int>(drive.size());
      AddTransformAxis(st, fmt::format("rotation{}", k + 1), slots[k],
                       driven ? used[drive[k].first].name : std::string(),
                       driven ? drive[k].second : 0.0);
    }
    for (int k = 0; k < 3; ++k) {
      AddTransformAxis(st, fmt::format("translation{}", k + 1), Eigen::Vector3d::Unit(k), "", 0);
    }
  }

  // How well the joint's axes are known, as a comment before it: OpenSim has no field for it.
  void AddUncertaintyNote(const std::string& name, const std::vector<AxisUncertainty>& u) {
    if (u.empty()) return;
    std::string text = fmt::format(
        " {}: axes known to (95 %, bootstrap of {} resamples of the "
        "postures):",
        name, u[0].resamples);
    for (size_t k = 0; k < u.size(); ++k) {
      text += fmt::format(" axis {} {:.2f} deg / {:.2f} mm{}", k + 1, u[k].direction_deg_95,
                          u[k].position_mm_95, k + 1 < u.size() ? ";" : " ");
    }
    joints_.append_child(pugi::node_comment).set_value(text.c_str());
  }

  // The postures the joint's fit left out (joint_fit.h), as a comment before it.
  void AddLeftOutNote(const std::string& name, const std::vector<LeftOutPosture>& left) {
    if (left.empty()) return;
    std::string text = fmt::format(" {}: postures left out of the fit:", name);
    for (size_t k = 0; k < left.size(); ++k) {
      // A posture name from a pose file is anyone's text: a control character would make the
      // document invalid XML (pugixml writes a "--" inside a comment as "- -" itself).
      std::string posture = left[k].posture;
      std::erase_if(posture,
                    [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; });
      text += fmt::format(" {} ({}){}", posture, left[k].reason, k + 1 < left.size() ? ";" : " ");
    }
    joints_.append_child(pugi::node_comment).set_value(text.c_str());
  }

  void AddJoint(Joint j) {
    const JointInfo& info = InfoOf(j);
    const std::string parent = BodyPath(info.parent), child = BodyPath(info.child);
    const RigidTransform tp = BodyFrame(info.parent), tc = BodyFrame(info.child);
    const std::string name(info.name);
    if (!model_.fitted[Index(j)]) {
      AddWeld(name, parent, tp, child, tc);
      return;
    }
    const JointAxes& a = model_.axes[Index(j)];
    const JointTypeInfo& type = InfoOf(a.type);
    const std::vector<Coordinate>& coords = model_.joint_coordinates[Index(j)];
    AddUncertaintyNote(name, model_.uncertainty[Index(j)]);
    AddLeftOutNote(name, model_.left_out[Index(j)]);
    switch (type.osim) {
      case OsimJoint::kPinJoint: {
        const RigidTransform at{FrameWithZ(a.axes[0].direction, axes_.col(0)), a.axes[0].point};
        pugi::xml_node p = joints_.append_child("PinJoint");
        p.append_attribute("name") = name.c_str();
        AddFrames(p, parent, tp, child, tc, at);
        AddCoordinate(p.append_child("coordinates"), coords.at(0));
        return;
      }
      case OsimJoint::kCustomJoint: {
        const RigidTransform at{axes_, a.axes[0].point};
        std::vector<Eigen::Vector3d> dirs;
        for (const JointAxis& x : a.axes) dirs.push_back(x.direction);
        std::vector<std::pair<int, double>> drive;
        if (type.coupled) {
          drive = {{0, 1.0}, {0, a.coupling}};
        } else {
          for (int k = 0; k < type.dof; ++k) drive.push_back({k, 1.0});
        }
        AddCustom(name, parent, tp, child, tc, at, dirs, coords, drive);
        return;
      }
      case OsimJoint::kJointChain: AddJointChain(name, parent, tp, child, tc, a, coords); return;
    }
  }

  // Axes that do not meet: a joint per axis, link bodies in between, each link's frame the
  // joint frame of its axis.
  void AddJointChain(const std::string& name, const std::string& parent, const RigidTransform& tp,
                     const std::string& child, const RigidTransform& tc, const JointAxes& a,
                     const std::vector<Coordinate>& coords) {
    std::string from = parent;
    RigidTransform from_frame = tp;
    for (size_t k = 0; k < a.axes.size(); ++k) {
      const RigidTransform at{axes_, a.axes[k].point};
      const bool last = k + 1 == a.axes.size();
      const std::string link = fmt::format("{}_link{}", name, k + 1);
      if (!last) AddLink(link);
      const std::string to = last ? child : fmt::format("/bodyset/{}", link);
      const RigidTransform to_frame = last ? tc : at;
      AddCustom(fmt::format("{}_{}", name, k + 1), from, from_frame, to, to_frame, at,
                {a.axes[k].direction}, {coords.at(k)}, {{0, 1.0}});
      from = to;
      from_frame = to_frame;
    }
  }

  const ModelKinematics& model_;
  const OsimModelOptions& options_;
  const Eigen::Matrix3d axes_;
  pugi::xml_document doc_;
  pugi::xml_node bodies_, joints_;
  std::array<bool, kBoneCount> included_{};
};

}  // namespace

RigidTransform OsimBodyFrame(const ModelKinematics& model, Bone bone) {
  return {HandAxes(model.frame), model.centroids[Index(bone)]};
}

Status CheckExportable(const ModelKinematics& k) {
  if (std::none_of(k.has_centroid.begin(), k.has_centroid.end(), [](bool b) { return b; })) {
    return InvalidArgumentError("model-invalid", "the model has no bones (no centroids)");
  }
  // OpenSim refuses a CustomJoint whose rotation axes are colinear (cross product <= 1e-5).
  for (const JointInfo& j : AllJoints()) {
    const JointAxes& a = k.axes[Index(j.joint)];
    if (!k.fitted[Index(j.joint)] || !InfoOf(a.type).intersecting) continue;
    for (size_t p = 0; p < a.axes.size(); ++p)
      for (size_t q = p + 1; q < a.axes.size(); ++q)
        if (a.axes[p].direction.cross(a.axes[q].direction).norm() <= 1e-5) {
          return InvalidArgumentError(
              "model-degenerate",
              fmt::format("{}: axes {} and {} are parallel, which OpenSim cannot load; pin a "
                          "simpler type for this joint and fit again",
                          j.name, p + 1, q + 1));
        }
  }
  return Status::Ok();
}

StatusOr<std::string> OsimModelXml(const ModelKinematics& model, const OsimModelOptions& options) {
  HANDKIN_RETURN_IF_ERROR(CheckExportable(model));
  return OsimWriter(model, options).Write();
}

}  // namespace handkin
