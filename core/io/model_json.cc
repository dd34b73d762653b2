#include "core/io/model_json.h"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "core/geometry/rotation.h"
#include "core/io/json_geometry.h"
#include "core/util/utf8.h"

namespace handkin {
namespace {

nlohmann::json NullIfEmpty(std::string_view s) {
  return s.empty() ? nlohmann::json(nullptr) : nlohmann::json(s);
}

nlohmann::json DiscrepancyJson(const Discrepancy& d) {
  return {{"rot_mean_deg", d.rot_mean_deg},
          {"rot_max_deg", d.rot_max_deg},
          {"trans_mean_mm", d.trans_mean_mm},
          {"trans_max_mm", d.trans_max_mm}};
}

nlohmann::json OptionalDiscrepancy(const std::optional<Discrepancy>& d) {
  return d ? DiscrepancyJson(*d) : nlohmann::json(nullptr);
}

nlohmann::json Degrees(const std::vector<double>& q) {
  nlohmann::json a = nlohmann::json::array();
  for (double v : q) a.push_back(RadToDeg(v));
  return a;
}

// Rows: the parent frame's axes in the scanner frame.
Eigen::Matrix3d ParentFrame(const HandFrame& f) {
  Eigen::Matrix3d m;
  m.row(0) = f.radial.transpose();
  m.row(1) = f.distal.transpose();
  m.row(2) = f.radial.cross(f.distal).transpose();
  return m;
}

nlohmann::json JointJson(const JointModel& m, const HandFit& fit, const PoseSet& poses) {
  const JointInfo& info = InfoOf(m.joint);
  nlohmann::json j = {{"name", std::string(info.name)},
                      {"parent", std::string(NameOf(info.parent))},
                      {"child", std::string(NameOf(info.child))},
                      {"fitted", m.fitted}};
  if (!m.fitted) return j;
  const JointTypeFitResult& s = m.selected();
  const JointTypeInfo& type = InfoOf(s.type);
  const Eigen::Matrix3d to_parent = ParentFrame(fit.frame);
  const Eigen::Vector3d origin = poses.Centroid(info.parent).value_or(Eigen::Vector3d::Zero());
  nlohmann::json axes = nlohmann::json::array();
  for (const JointAxis& a : s.axes.axes) {
    axes.push_back({{"direction", ToJson(a.direction)},
                    {"point_mm", ToJson(a.point)},
                    {"in_parent",
                     {{"direction", ToJson(Eigen::Vector3d(to_parent * a.direction))},
                      {"point_mm", ToJson(Eigen::Vector3d(to_parent * (a.point - origin)))}}}});
  }
  nlohmann::json coordinates = nlohmann::json::array(), ranges = nlohmann::json::array();
  for (const Coordinate& c : m.Coordinates()) {
    coordinates.push_back(
        {{"name", c.name}, {"role", std::string(NameOf(c.role))}, {"range_deg", c.range_deg}});
    ranges.push_back(c.range_deg);
  }
  nlohmann::json angles = nlohmann::json::object(), errors = nlohmann::json::object();
  for (size_t r = 0; r < s.postures.size(); ++r) {
    if (s.angles[r].empty()) continue;
    angles[s.postures[r]] = Degrees(s.angles[r]);
    errors[s.postures[r]] = {{"rot_deg", s.rot_error_deg[r]}, {"trans_mm", s.trans_error_mm[r]}};
  }
  nlohmann::json candidates = nlohmann::json::array();
  for (const JointTypeFitResult& c : m.candidates) {
    candidates.push_back({{"type", std::string(NameOf(c.type))},
                          {"dof", InfoOf(c.type).dof},
                          {"meets_limits", c.discrepancy.rot_mean_deg <= fit.limits.rot_deg &&
                                               c.discrepancy.trans_mean_mm <= fit.limits.trans_mm},
                          {"discrepancy", DiscrepancyJson(c.discrepancy)},
                          {"loocv", OptionalDiscrepancy(c.loocv)},
                          {"converged", c.converged}});
  }
  j.update({{"type", std::string(type.name)},
            {"dof", type.dof},
            {"pinned", m.pinned},
            {"meets_limits", m.meets_limits},
            {"axes", axes},
            {"coupling", type.coupled ? nlohmann::json(s.axes.coupling) : nlohmann::json(nullptr)},
            {"coordinates", coordinates},
            {"angles_deg", angles},
            {"range_deg", ranges},
            {"discrepancy", DiscrepancyJson(s.discrepancy)},
            {"loocv", OptionalDiscrepancy(s.loocv)},
            {"posture_errors", errors},
            {"candidates", candidates}});
  return j;
}

nlohmann::json ChainJson(const FingerChainFit& c) {
  nlohmann::json bones = nlohmann::json::array(), postures = nlohmann::json::array();
  for (Bone b : c.bones) bones.push_back(std::string(NameOf(b)));
  for (const ChainPostureFit& p : c.postures) {
    nlohmann::json angles = nlohmann::json::object(), residuals = nlohmann::json::array();
    for (size_t k = 0; k < c.joints.size(); ++k)
      angles[std::string(NameOf(c.joints[k]))] = Degrees(p.angles[k]);
    for (const BoneResidual& r : p.residuals) {
      residuals.push_back({{"bone", std::string(NameOf(r.bone))},
                           {"rot_deg", r.rot_deg},
                           {"trans_mm", r.trans_mm}});
    }
    postures.push_back({{"posture", p.posture}, {"angles_deg", angles}, {"residuals", residuals}});
  }
  return {{"finger", c.finger},
          {"bones", bones},
          {"rot_mean_deg", c.rot_mean_deg},
          {"trans_mean_mm", c.trans_mean_mm},
          {"postures", postures}};
}

StatusOr<Coordinate> CoordinateFromJson(Joint joint, const nlohmann::json& c) {
  const auto invalid = [joint](std::string_view why) {
    return InvalidArgumentError("model-invalid",
                                fmt::format("{}: a coordinate {}", NameOf(joint), why));
  };
  if (!c.is_object() || !c.contains("name") || !c["name"].is_string())
    return invalid("needs a name");
  Coordinate out{c["name"].get<std::string>(), MotionRole::kFlexion, {0.0, 0.0}};
  if (const auto role = MotionRoleFromName(c.value("role", ""))) out.role = *role;
  if (c.contains("range_deg")) {
    const nlohmann::json& r = c["range_deg"];
    if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number() ||
        r[0].get<double>() > r[1].get<double>())
      return invalid("range_deg is [min, max]");
    out.range_deg = {r[0].get<double>(), r[1].get<double>()};
  }
  return out;
}

}  // namespace

nlohmann::json ModelJson(const HandFit& fit, const PoseSet& poses, const ModelJsonOptions& o) {
  nlohmann::json joints = nlohmann::json::array();
  for (const JointModel& m : fit.joints) joints.push_back(JointJson(m, fit, poses));
  nlohmann::json out = {
      {"id", NullIfEmpty(o.id)},
      {"hand", NullIfEmpty(o.hand)},
      {"limits", {{"rot_deg", fit.limits.rot_deg}, {"trans_mm", fit.limits.trans_mm}}},
      {"dof", fit.dof},
      {"postures", fit.postures},
      {"frame",
       {{"distal", ToJson(fit.frame.distal)},
        {"palmar", ToJson(fit.frame.palmar)},
        {"radial", ToJson(fit.frame.radial)}}},
      {"joints", joints}};
  nlohmann::json bones = nlohmann::json::array();
  for (const BoneInfo& b : AllBones()) {
    if (const auto c = poses.Centroid(b.bone))
      bones.push_back({{"name", std::string(b.name)}, {"centroid_mm", ToJson(*c)}});
  }
  out["bones"] = bones;
  if (!o.reference_posture.empty()) out["reference_posture"] = o.reference_posture;
  if (o.chains) {
    nlohmann::json chains = nlohmann::json::array();
    for (const FingerChainFit& c : *o.chains) chains.push_back(ChainJson(c));
    out["chains"] = chains;
  }
  return out;
}

StatusOr<HandFitOptions> FitOptionsFromJson(const nlohmann::json& body,
                                            nlohmann::json* normalized) {
  const auto invalid = [](std::string why) {
    return InvalidArgumentError("fit-options-invalid", std::move(why));
  };
  if (!body.is_object()) return invalid("a fit request is a JSON object");
  nlohmann::json params = nlohmann::json::object();
  const bool limits = body.contains("rot_limit_deg") || body.contains("trans_limit_mm");
  if (body.contains("preset") && limits)
    return invalid("give either preset or rot_limit_deg and trans_limit_mm");
  HandFitOptions o;
  if (body.contains("preset")) {
    if (!body["preset"].is_string()) return invalid("preset must be a string");
    HANDKIN_ASSIGN_OR_RETURN(o, HandFitOptions::Preset(body["preset"].get<std::string>()));
    params["preset"] = body["preset"];
  } else if (limits) {
    if (!body.contains("rot_limit_deg") || !body["rot_limit_deg"].is_number() ||
        !body.contains("trans_limit_mm") || !body["trans_limit_mm"].is_number()) {
      return invalid("rot_limit_deg and trans_limit_mm are numbers, given together");
    }
    o.limits = {body["rot_limit_deg"].get<double>(), body["trans_limit_mm"].get<double>()};
    params["rot_limit_deg"] = o.limits.rot_deg;
    params["trans_limit_mm"] = o.limits.trans_mm;
  } else {
    params["preset"] = "intermediate";
  }
  if (body.contains("joint_types")) {
    if (!body["joint_types"].is_object()) return invalid("joint_types maps joints to types");
    for (const auto& [name, type] : body["joint_types"].items()) {
      const auto joint = JointFromName(name);
      const auto t = type.is_string() ? JointTypeFromName(type.get<std::string>()) : std::nullopt;
      if (!joint || !t) {
        // Echoed bounded and as valid UTF-8: the request is a client's.
        const std::string what =
            type.is_string() ? ValidUtf8(type.get<std::string>().substr(0, 64)) : type.type_name();
        return invalid(fmt::format("joint_types: '{}' must be a joint and '{}' a joint type",
                                   ValidUtf8(name.substr(0, 64)), what));
      }
      o.pinned[Index(*joint)] = *t;
    }
    params["joint_types"] = body["joint_types"];
  }
  std::string why;
  if (!o.IsValid(&why)) return invalid(why);
  if (normalized) *normalized = std::move(params);
  return o;
}

StatusOr<ModelKinematics> ModelKinematicsFromJson(const nlohmann::json& model) {
  const auto invalid = [](std::string why) {
    return InvalidArgumentError("model-invalid", std::move(why));
  };
  if (!model.is_object() || !model.contains("joints") || !model["joints"].is_array())
    return invalid("a model JSON has joints");
  ModelKinematics k;
  for (JointAxes& a : k.axes) a = {JointType::k1a, {JointAxis{}}, 0.0};
  k.centroids.fill(Eigen::Vector3d::Zero());  // Eigen leaves them uninitialised otherwise
  for (const auto& j : model["joints"]) {
    const auto joint = JointFromName(j.value("name", ""));
    if (!joint) return invalid(fmt::format("unknown joint {}", j.value("name", "")));
    if (!j.value("fitted", false)) continue;
    const auto type = JointTypeFromName(j.value("type", ""));
    if (!type) return invalid(fmt::format("{}: unknown type", NameOf(*joint)));
    JointAxes a;
    a.type = *type;
    a.coupling = j["coupling"].is_number() ? j["coupling"].get<double>() : 0.0;
    for (const auto& axis : j["axes"]) {
      HANDKIN_ASSIGN_OR_RETURN(const Eigen::Vector3d d, Vector3FromJson(axis["direction"]));
      HANDKIN_ASSIGN_OR_RETURN(const Eigen::Vector3d p, Vector3FromJson(axis["point_mm"]));
      a.axes.push_back({d.normalized(), p});
    }
    if (static_cast<int>(a.axes.size()) != InfoOf(*type).axes)
      return invalid(
          fmt::format("{}: {} axes for a {}", NameOf(*joint), a.axes.size(), NameOf(*type)));
    k.axes[Index(*joint)] = a;
    k.fitted[Index(*joint)] = true;
    int index = 0;
    for (const auto& c : j["coordinates"]) {
      HANDKIN_ASSIGN_OR_RETURN(Coordinate coordinate, CoordinateFromJson(*joint, c));
      k.coordinates[coordinate.name] = {*joint, index++};
      k.joint_coordinates[Index(*joint)].push_back(std::move(coordinate));
    }
    if (index != InfoOf(*type).dof)
      return invalid(
          fmt::format("{}: {} coordinates for a {}", NameOf(*joint), index, NameOf(*type)));
  }
  if (model.contains("frame") && model["frame"].is_object()) {
    const nlohmann::json& f = model["frame"];
    HANDKIN_ASSIGN_OR_RETURN(k.frame.distal, Vector3FromJson(f.value("distal", nlohmann::json())));
    HANDKIN_ASSIGN_OR_RETURN(k.frame.palmar, Vector3FromJson(f.value("palmar", nlohmann::json())));
    HANDKIN_ASSIGN_OR_RETURN(k.frame.radial, Vector3FromJson(f.value("radial", nlohmann::json())));
  }
  if (model.contains("bones")) {
    for (const auto& b : model["bones"]) {
      const auto bone = BoneFromName(b.value("name", ""));
      if (!bone) continue;
      HANDKIN_ASSIGN_OR_RETURN(k.centroids[Index(*bone)], Vector3FromJson(b["centroid_mm"]));
      k.has_centroid[Index(*bone)] = true;
    }
  }
  return k;
}

StatusOr<nlohmann::json> ModelPoseJson(const ModelKinematics& k, const nlohmann::json& request) {
  JointCoordinates q;
  for (int j = 0; j < kJointCount; ++j) q[j].assign(InfoOf(k.axes[j].type).dof, 0.0);
  if (request.contains("coordinates")) {
    if (!request["coordinates"].is_object()) {
      return InvalidArgumentError("pose-request-invalid",
                                  "coordinates maps names such as MCP2_flexion to degrees");
    }
    for (const auto& [name, value] : request["coordinates"].items()) {
      const auto it = k.coordinates.find(name);
      // A joint angle beyond a hundred turns is no posture of a hand.
      constexpr double kMaxDegrees = 36000;
      if (it == k.coordinates.end() || !value.is_number() ||
          !(std::abs(value.get<double>()) <= kMaxDegrees)) {
        return InvalidArgumentError(
            "pose-request-invalid",
            fmt::format("'{}' is not a coordinate of this model, or its value not a number of "
                        "degrees within +-36000",
                        name));
      }
      q[Index(it->second.first)][static_cast<size_t>(it->second.second)] =
          DegToRad(value.get<double>());
    }
  }
  const auto poses = ForwardKinematics(k.axes, RigidTransform::Identity(), q);
  nlohmann::json out = nlohmann::json::array();
  for (const BoneInfo& b : AllBones()) {
    // A bone the model has no centroid of (not scanned, not fitted) has no pose to give.
    if (!k.has_centroid[Index(b.bone)]) continue;
    out.push_back(BonePoseJson("", b.bone, poses[Index(b.bone)], k.centroids[Index(b.bone)]));
    out.back().erase("posture");
  }
  return nlohmann::json{{"poses", out}};
}

}  // namespace handkin
