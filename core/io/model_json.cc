#include "core/io/model_json.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/geometry/rotation.h"
#include "core/io/json_geometry.h"
#include "core/io/json_parse.h"
#include "core/util/utf8.h"

namespace handkin {
namespace {

nlohmann::json DiscrepancyJson(const Discrepancy& d) {
  return {{"rot_mean_deg", d.rot_mean_deg},
          {"rot_max_deg", d.rot_max_deg},
          {"trans_mean_mm", d.trans_mean_mm},
          {"trans_max_mm", d.trans_max_mm}};
}

nlohmann::json OptionalDiscrepancy(const std::optional<Discrepancy>& d) {
  return d ? DiscrepancyJson(*d) : nlohmann::json(nullptr);
}

template <typename T>
nlohmann::json OrNull(const std::optional<T>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

}  // namespace

nlohmann::json AxesJson(const std::vector<JointAxis>& axes, const std::vector<JointAxis>& in_parent,
                        const std::vector<AxisUncertainty>& uncertainty) {
  nlohmann::json out = nlohmann::json::array();
  for (size_t i = 0; i < axes.size(); ++i) {
    nlohmann::json u = nullptr;
    if (i < uncertainty.size()) {
      const AxisUncertainty& a = uncertainty[i];
      u = {{"direction_deg_95", a.direction_deg_95},
           {"position_mm_95", a.position_mm_95},
           {"method", a.method},
           {"resamples", a.resamples}};
    }
    out.push_back({{"direction", ToJson(axes[i].direction)},
                   {"point_mm", ToJson(axes[i].point)},
                   {"in_parent",
                    {{"direction", ToJson(in_parent[i].direction)},
                     {"point_mm", ToJson(in_parent[i].point)}}},
                   {"uncertainty", std::move(u)}});
  }
  return out;
}

nlohmann::json LeftOutJson(const std::vector<LeftOutPosture>& left_out) {
  nlohmann::json out = nlohmann::json::array();
  for (const LeftOutPosture& p : left_out) {
    out.push_back({{"posture", p.posture},
                   {"rot_deg", p.rot_deg},
                   {"trans_mm", p.trans_mm},
                   {"reason", p.reason}});
  }
  return out;
}

nlohmann::json JointTypesJson(const std::vector<JointType>& types) {
  nlohmann::json out = nlohmann::json::array();
  for (JointType t : types) out.push_back(std::string(NameOf(t)));
  return out;
}

namespace {

nlohmann::json JointJson(const ModelJoint& m, const Model& model) {
  const JointInfo& info = InfoOf(m.joint);
  nlohmann::json j = {{"name", std::string(info.name)},
                      {"parent", std::string(NameOf(info.parent))},
                      {"child", std::string(NameOf(info.child))},
                      {"fitted", m.fitted}};
  if (!m.fitted) return j;
  const JointTypeInfo& type = InfoOf(m.type());
  nlohmann::json axes = AxesJson(m.axes.axes, model.AxesInParent(m.joint), m.uncertainty);
  nlohmann::json coordinates = nlohmann::json::array(), ranges = nlohmann::json::array();
  for (const Coordinate& c : m.coordinates) {
    coordinates.push_back(
        {{"name", c.name}, {"role", std::string(NameOf(c.role))}, {"range_deg", c.range_deg}});
    ranges.push_back(c.range_deg);
  }
  nlohmann::json angles = nlohmann::json::object(), errors = nlohmann::json::object();
  for (const auto& [posture, q] : m.angles_deg) angles[posture] = q;
  for (const auto& [posture, e] : m.posture_errors)
    errors[posture] = {{"rot_deg", e.rot_deg}, {"trans_mm", e.trans_mm}};
  nlohmann::json candidates = nlohmann::json::array();
  for (const ModelCandidate& c : m.candidates) {
    candidates.push_back({{"type", std::string(NameOf(c.type))},
                          {"dof", InfoOf(c.type).dof},
                          {"meets_limits", c.meets_limits},
                          {"discrepancy", DiscrepancyJson(c.discrepancy)},
                          {"loocv", OptionalDiscrepancy(c.loocv)},
                          {"converged", c.converged},
                          {"left_out", c.left_out},
                          {"bic", OrNull(c.bic)}});
  }
  j.update({{"type", std::string(type.name)},
            {"dof", type.dof},
            {"pinned", m.pinned},
            {"meets_limits", m.meets_limits},
            {"axes", axes},
            {"coupling", type.coupled ? nlohmann::json(m.axes.coupling) : nlohmann::json(nullptr)},
            {"coordinates", coordinates},
            {"angles_deg", angles},
            {"range_deg", ranges},
            {"discrepancy", DiscrepancyJson(m.discrepancy)},
            {"loocv", OptionalDiscrepancy(m.loocv)},
            {"posture_errors", errors},
            {"left_out", LeftOutJson(m.left_out)},
            {"indistinguishable_from", JointTypesJson(m.indistinguishable_from)},
            {"candidates", candidates}});
  return j;
}

nlohmann::json ChainJson(const ModelChain& c) {
  nlohmann::json bones = nlohmann::json::array(), postures = nlohmann::json::array();
  for (Bone b : c.bones) bones.push_back(std::string(NameOf(b)));
  for (const ModelChainPosture& p : c.postures) {
    nlohmann::json angles = nlohmann::json::object(), residuals = nlohmann::json::array();
    for (const auto& [joint, q] : p.angles_deg) angles[joint] = q;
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

// Decoding. A stored model came from this code, but it is read as any document is: every
// member checked before it is used, a clear "model-invalid" for one of another shape.
Status Invalid(std::string why) {
  return InvalidArgumentError("model-invalid", std::move(why));
}

// `key` of `j` as a number: absent leaves `out` as it is; null (how a document writes a value
// that was not finite) is NaN.
Status ReadNumber(const nlohmann::json& j, const char* key, double* out, std::string_view what) {
  if (!j.contains(key)) return Status::Ok();
  if (j[key].is_null()) {
    *out = std::numeric_limits<double>::quiet_NaN();
    return Status::Ok();
  }
  if (!j[key].is_number()) return Invalid(fmt::format("{}: {} must be a number", what, key));
  *out = j[key].get<double>();
  return Status::Ok();
}

Status ReadBool(const nlohmann::json& j, const char* key, bool* out, std::string_view what) {
  if (!j.contains(key) || j[key].is_null()) return Status::Ok();
  if (!j[key].is_boolean()) return Invalid(fmt::format("{}: {} must be true or false", what, key));
  *out = j[key].get<bool>();
  return Status::Ok();
}

// A vector member, its error named as the model's.
StatusOr<Eigen::Vector3d> ReadVector(const nlohmann::json& j, const char* key,
                                     std::string_view what) {
  StatusOr<Eigen::Vector3d> v =
      Vector3FromJson(j.is_object() && j.contains(key) ? j[key] : nlohmann::json());
  if (!v.ok()) return Invalid(fmt::format("{}: {} is [x, y, z]", what, key));
  return v;
}

StatusOr<std::optional<std::string>> ReadString(const nlohmann::json& j, const char* key) {
  if (!j.contains(key) || j[key].is_null()) return std::optional<std::string>();
  if (!j[key].is_string()) return Invalid(fmt::format("{} must be a string", key));
  return std::optional<std::string>(j[key].get<std::string>());
}

StatusOr<AxisUncertainty> UncertaintyFromJson(const nlohmann::json& j, std::string_view what) {
  if (!j.is_object()) return Invalid(fmt::format("{}: an axis's uncertainty is an object", what));
  AxisUncertainty u;
  HANDKIN_RETURN_IF_ERROR(ReadNumber(j, "direction_deg_95", &u.direction_deg_95, what));
  HANDKIN_RETURN_IF_ERROR(ReadNumber(j, "position_mm_95", &u.position_mm_95, what));
  if (u.direction_deg_95 < 0 || u.position_mm_95 < 0)
    return Invalid(fmt::format("{}: an axis's uncertainty is not negative", what));
  HANDKIN_ASSIGN_OR_RETURN(const std::optional<std::string> method, ReadString(j, "method"));
  if (method) u.method = *method;
  if (j.contains("resamples") && !j["resamples"].is_null()) {
    const StatusOr<int64_t> n = IntegerMember(j, "resamples", 0, 1000000, "model-invalid");
    if (!n.ok()) return n.status().WithContext(what);
    u.resamples = static_cast<int>(*n);
  }
  return u;
}

StatusOr<std::optional<Discrepancy>> DiscrepancyFromJson(const nlohmann::json& j, const char* key,
                                                         std::string_view what) {
  if (!j.contains(key) || j[key].is_null()) return std::optional<Discrepancy>();
  const nlohmann::json& d = j[key];
  if (!d.is_object()) return Invalid(fmt::format("{}: {} is an object", what, key));
  Discrepancy out;
  HANDKIN_RETURN_IF_ERROR(ReadNumber(d, "rot_mean_deg", &out.rot_mean_deg, what));
  HANDKIN_RETURN_IF_ERROR(ReadNumber(d, "rot_max_deg", &out.rot_max_deg, what));
  HANDKIN_RETURN_IF_ERROR(ReadNumber(d, "trans_mean_mm", &out.trans_mean_mm, what));
  HANDKIN_RETURN_IF_ERROR(ReadNumber(d, "trans_max_mm", &out.trans_max_mm, what));
  return std::optional<Discrepancy>(out);
}

StatusOr<std::vector<double>> NumbersFromJson(const nlohmann::json& j, std::string_view what) {
  if (!j.is_array()) return Invalid(fmt::format("{}: a list of numbers", what));
  std::vector<double> out;
  for (const auto& v : j) {
    if (!v.is_number()) return Invalid(fmt::format("{}: a list of numbers", what));
    out.push_back(v.get<double>());
  }
  return out;
}

// {"<name>": [numbers], ...} - angles per posture or per joint.
StatusOr<std::map<std::string, std::vector<double>>> AnglesFromJson(const nlohmann::json& j,
                                                                    const char* key,
                                                                    std::string_view what) {
  std::map<std::string, std::vector<double>> out;
  if (!j.contains(key) || j[key].is_null()) return out;
  if (!j[key].is_object()) return Invalid(fmt::format("{}: {} is an object", what, key));
  for (const auto& [name, q] : j[key].items()) {
    HANDKIN_ASSIGN_OR_RETURN(out[name], NumbersFromJson(q, what));
  }
  return out;
}

StatusOr<Coordinate> CoordinateFromJson(Joint joint, const nlohmann::json& c) {
  const auto invalid = [joint](std::string_view why) {
    return InvalidArgumentError("model-invalid",
                                fmt::format("{}: a coordinate {}", NameOf(joint), why));
  };
  if (!c.is_object() || !c.contains("name") || !c["name"].is_string())
    return invalid("needs a name");
  Coordinate out{c["name"].get<std::string>(), MotionRole::kFlexion, {0.0, 0.0}};
  if (c.contains("role") && !c["role"].is_null()) {
    const auto role =
        c["role"].is_string() ? MotionRoleFromName(c["role"].get<std::string>()) : std::nullopt;
    if (!role) return invalid("has a role: flexion, abduction or rotation");
    out.role = *role;
  }
  if (c.contains("range_deg")) {
    const nlohmann::json& r = c["range_deg"];
    if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number() ||
        r[0].get<double>() > r[1].get<double>())
      return invalid("range_deg is [min, max]");
    out.range_deg = {r[0].get<double>(), r[1].get<double>()};
  }
  return out;
}

StatusOr<ModelCandidate> CandidateFromJson(const nlohmann::json& c, std::string_view joint) {
  if (!c.is_object()) return Invalid(fmt::format("{}: a candidate is an object", joint));
  const auto type = c.contains("type") && c["type"].is_string()
                        ? JointTypeFromName(c["type"].get<std::string>())
                        : std::nullopt;
  if (!type) return Invalid(fmt::format("{}: a candidate of an unknown type", joint));
  ModelCandidate out;
  out.type = *type;
  HANDKIN_RETURN_IF_ERROR(ReadBool(c, "meets_limits", &out.meets_limits, joint));
  HANDKIN_RETURN_IF_ERROR(ReadBool(c, "converged", &out.converged, joint));
  HANDKIN_ASSIGN_OR_RETURN(const auto d, DiscrepancyFromJson(c, "discrepancy", joint));
  out.discrepancy = d.value_or(Discrepancy{});
  HANDKIN_ASSIGN_OR_RETURN(out.loocv, DiscrepancyFromJson(c, "loocv", joint));
  if (c.contains("left_out") && !c["left_out"].is_null()) {
    const StatusOr<int64_t> n = IntegerMember(c, "left_out", 0, 1000000, "model-invalid");
    if (!n.ok()) return n.status().WithContext(joint);
    out.left_out = static_cast<int>(*n);
  }
  if (c.contains("bic") && !c["bic"].is_null()) {
    if (!c["bic"].is_number())
      return Invalid(fmt::format("{}: a candidate's bic is a number", joint));
    out.bic = c["bic"].get<double>();
  }
  return out;
}

StatusOr<LeftOutPosture> LeftOutFromJson(const nlohmann::json& p, std::string_view joint) {
  if (!p.is_object() || !p.contains("posture") || !p["posture"].is_string())
    return Invalid(fmt::format("{}: a left-out posture is an object naming its posture", joint));
  LeftOutPosture out;
  out.posture = p["posture"].get<std::string>();
  if (!p.contains("rot_deg") || !p.contains("trans_mm"))
    return Invalid(fmt::format("{}: a left-out posture has rot_deg and trans_mm", joint));
  HANDKIN_RETURN_IF_ERROR(ReadNumber(p, "rot_deg", &out.rot_deg, joint));
  HANDKIN_RETURN_IF_ERROR(ReadNumber(p, "trans_mm", &out.trans_mm, joint));
  if (!(out.rot_deg >= 0 && out.trans_mm >= 0))
    return Invalid(fmt::format("{}: a left-out posture's residuals are numbers >= 0", joint));
  HANDKIN_ASSIGN_OR_RETURN(const std::optional<std::string> reason, ReadString(p, "reason"));
  if (reason) out.reason = *reason;
  return out;
}

// The members of a fitted joint (`out.joint` and `fitted` set).
Status FittedJointFromJson(const nlohmann::json& j, ModelJoint& out) {
  const std::string_view name = NameOf(out.joint);
  const auto type = j.contains("type") && j["type"].is_string()
                        ? JointTypeFromName(j["type"].get<std::string>())
                        : std::nullopt;
  if (!type) return Invalid(fmt::format("{}: unknown type", name));
  out.axes = {*type, {}, 0.0};
  HANDKIN_RETURN_IF_ERROR(ReadNumber(j, "coupling", &out.axes.coupling, name));
  if (!j.contains("axes") || !j["axes"].is_array())
    return Invalid(fmt::format("{}: axes is a list", name));
  for (const auto& axis : j["axes"]) {
    if (!axis.is_object()) return Invalid(fmt::format("{}: an axis is an object", name));
    HANDKIN_ASSIGN_OR_RETURN(const Eigen::Vector3d d, ReadVector(axis, "direction", name));
    HANDKIN_ASSIGN_OR_RETURN(const Eigen::Vector3d p, ReadVector(axis, "point_mm", name));
    if (!(d.norm() > 1e-9)) return Invalid(fmt::format("{}: an axis without direction", name));
    out.axes.axes.push_back({d, p});  // as stored; KinematicsOf normalises
    if (axis.contains("uncertainty") && !axis["uncertainty"].is_null()) {
      HANDKIN_ASSIGN_OR_RETURN(AxisUncertainty u, UncertaintyFromJson(axis["uncertainty"], name));
      out.uncertainty.push_back(std::move(u));
    }
  }
  if (!out.uncertainty.empty() && out.uncertainty.size() != out.axes.axes.size())
    return Invalid(fmt::format("{}: an uncertainty for every axis or for none", name));
  if (static_cast<int>(out.axes.axes.size()) != InfoOf(*type).axes)
    return Invalid(fmt::format("{}: {} axes for a {}", name, out.axes.axes.size(), NameOf(*type)));
  if (!j.contains("coordinates") || !j["coordinates"].is_array())
    return Invalid(fmt::format("{}: coordinates is a list", name));
  for (const auto& c : j["coordinates"]) {
    HANDKIN_ASSIGN_OR_RETURN(Coordinate coordinate, CoordinateFromJson(out.joint, c));
    out.coordinates.push_back(std::move(coordinate));
  }
  if (static_cast<int>(out.coordinates.size()) != InfoOf(*type).dof)
    return Invalid(
        fmt::format("{}: {} coordinates for a {}", name, out.coordinates.size(), NameOf(*type)));
  HANDKIN_RETURN_IF_ERROR(ReadBool(j, "pinned", &out.pinned, name));
  HANDKIN_RETURN_IF_ERROR(ReadBool(j, "meets_limits", &out.meets_limits, name));
  HANDKIN_ASSIGN_OR_RETURN(out.angles_deg, AnglesFromJson(j, "angles_deg", name));
  if (j.contains("posture_errors") && !j["posture_errors"].is_null()) {
    if (!j["posture_errors"].is_object())
      return Invalid(fmt::format("{}: posture_errors is an object", name));
    for (const auto& [posture, e] : j["posture_errors"].items()) {
      if (!e.is_object() || !e.contains("rot_deg") || !e.contains("trans_mm"))
        return Invalid(fmt::format("{}: a posture error has rot_deg and trans_mm", name));
      PostureError& error = out.posture_errors[posture];
      HANDKIN_RETURN_IF_ERROR(ReadNumber(e, "rot_deg", &error.rot_deg, name));
      HANDKIN_RETURN_IF_ERROR(ReadNumber(e, "trans_mm", &error.trans_mm, name));
    }
  }
  HANDKIN_ASSIGN_OR_RETURN(const auto d, DiscrepancyFromJson(j, "discrepancy", name));
  out.discrepancy = d.value_or(Discrepancy{});
  HANDKIN_ASSIGN_OR_RETURN(out.loocv, DiscrepancyFromJson(j, "loocv", name));
  if (j.contains("left_out") && !j["left_out"].is_null()) {
    if (!j["left_out"].is_array()) return Invalid(fmt::format("{}: left_out is a list", name));
    for (const auto& p : j["left_out"]) {
      HANDKIN_ASSIGN_OR_RETURN(LeftOutPosture left, LeftOutFromJson(p, name));
      out.left_out.push_back(std::move(left));
    }
  }
  if (j.contains("indistinguishable_from") && !j["indistinguishable_from"].is_null()) {
    const nlohmann::json& types = j["indistinguishable_from"];
    if (!types.is_array() || types.size() > kJointTypeCount)
      return Invalid(fmt::format("{}: indistinguishable_from is a list of joint types", name));
    for (const auto& t : types) {
      const auto simpler = t.is_string() ? JointTypeFromName(t.get<std::string>()) : std::nullopt;
      if (!simpler)
        return Invalid(fmt::format("{}: indistinguishable_from names joint types", name));
      out.indistinguishable_from.push_back(*simpler);
    }
  }
  if (j.contains("candidates") && !j["candidates"].is_null()) {
    if (!j["candidates"].is_array()) return Invalid(fmt::format("{}: candidates is a list", name));
    for (const auto& c : j["candidates"]) {
      HANDKIN_ASSIGN_OR_RETURN(ModelCandidate candidate, CandidateFromJson(c, name));
      out.candidates.push_back(std::move(candidate));
    }
  }
  return Status::Ok();
}

StatusOr<BoneResidual> ResidualFromJson(const nlohmann::json& r) {
  const auto bone = r.is_object() && r.contains("bone") && r["bone"].is_string()
                        ? BoneFromName(r["bone"].get<std::string>())
                        : std::nullopt;
  if (!bone) return Invalid("chains: a residual names its bone");
  BoneResidual out{*bone, 0, 0};
  HANDKIN_RETURN_IF_ERROR(ReadNumber(r, "rot_deg", &out.rot_deg, "chains"));
  HANDKIN_RETURN_IF_ERROR(ReadNumber(r, "trans_mm", &out.trans_mm, "chains"));
  return out;
}

StatusOr<ModelChain> ChainFromJson(const nlohmann::json& c) {
  if (!c.is_object() || !c.contains("finger") || !c["finger"].is_number_integer())
    return Invalid("chains: a chain names its finger");
  ModelChain out;
  out.finger = c["finger"].get<int>();
  if (c.contains("bones")) {
    if (!c["bones"].is_array()) return Invalid("chains: bones is a list");
    for (const auto& b : c["bones"]) {
      const auto bone = b.is_string() ? BoneFromName(b.get<std::string>()) : std::nullopt;
      if (!bone) return Invalid("chains: bones are bone names");
      out.bones.push_back(*bone);
    }
  }
  HANDKIN_RETURN_IF_ERROR(ReadNumber(c, "rot_mean_deg", &out.rot_mean_deg, "chains"));
  HANDKIN_RETURN_IF_ERROR(ReadNumber(c, "trans_mean_mm", &out.trans_mean_mm, "chains"));
  if (!c.contains("postures")) return out;
  if (!c["postures"].is_array()) return Invalid("chains: postures is a list");
  for (const auto& p : c["postures"]) {
    if (!p.is_object() || !p.contains("posture") || !p["posture"].is_string())
      return Invalid("chains: a posture is named");
    ModelChainPosture posture{p["posture"].get<std::string>(), {}, {}};
    HANDKIN_ASSIGN_OR_RETURN(posture.angles_deg, AnglesFromJson(p, "angles_deg", "chains"));
    if (p.contains("residuals")) {
      if (!p["residuals"].is_array()) return Invalid("chains: residuals is a list");
      for (const auto& r : p["residuals"]) {
        HANDKIN_ASSIGN_OR_RETURN(BoneResidual residual, ResidualFromJson(r));
        posture.residuals.push_back(residual);
      }
    }
    out.postures.push_back(std::move(posture));
  }
  return out;
}

Status FrameFromJson(const nlohmann::json& f, HandFrame& frame) {
  if (!f.is_object()) return Invalid("frame is an object");
  HANDKIN_ASSIGN_OR_RETURN(frame.distal, ReadVector(f, "distal", "frame"));
  HANDKIN_ASSIGN_OR_RETURN(frame.palmar, ReadVector(f, "palmar", "frame"));
  HANDKIN_ASSIGN_OR_RETURN(frame.radial, ReadVector(f, "radial", "frame"));
  return Status::Ok();
}

Status JointsFromJson(const nlohmann::json& joints, Model& m) {
  std::array<bool, kJointCount> seen{};
  for (const auto& j : joints) {
    const auto joint = j.is_object() && j.contains("name") && j["name"].is_string()
                           ? JointFromName(j["name"].get<std::string>())
                           : std::nullopt;
    if (!joint) return Invalid("a joint is an object named as one of the 18 joints");
    if (seen[Index(*joint)]) return Invalid(fmt::format("{} appears twice", NameOf(*joint)));
    seen[Index(*joint)] = true;
    ModelJoint& out = m.joints[Index(*joint)];
    HANDKIN_RETURN_IF_ERROR(ReadBool(j, "fitted", &out.fitted, NameOf(*joint)));
    if (out.fitted) HANDKIN_RETURN_IF_ERROR(FittedJointFromJson(j, out));
  }
  return Status::Ok();
}

Status BonesFromJson(const nlohmann::json& bones, Model& m) {
  if (!bones.is_array()) return Invalid("bones is a list");
  for (const auto& b : bones) {
    const auto bone = b.is_object() && b.contains("name") && b["name"].is_string()
                          ? BoneFromName(b["name"].get<std::string>())
                          : std::nullopt;
    if (!bone) continue;  // a structure that is no bone of the model
    HANDKIN_ASSIGN_OR_RETURN(m.centroids[Index(*bone)],
                             ReadVector(b, "centroid_mm", NameOf(*bone)));
  }
  return Status::Ok();
}

}  // namespace

nlohmann::json ModelJson(const Model& m) {
  nlohmann::json joints = nlohmann::json::array();
  for (const ModelJoint& j : m.joints) joints.push_back(JointJson(j, m));
  nlohmann::json out = {
      {"id", OrNull(m.id)},
      {"hand", OrNull(m.hand)},
      {"limits", {{"rot_deg", m.limits.rot_deg}, {"trans_mm", m.limits.trans_mm}}},
      {"selection", std::string(NameOf(m.selection))},
      {"dof", m.dof},
      {"postures", m.postures},
      {"frame",
       {{"distal", ToJson(m.frame.distal)},
        {"palmar", ToJson(m.frame.palmar)},
        {"radial", ToJson(m.frame.radial)}}},
      {"joints", joints}};
  nlohmann::json bones = nlohmann::json::array();
  for (const BoneInfo& b : AllBones()) {
    if (const auto& c = m.centroids[Index(b.bone)])
      bones.push_back({{"name", std::string(b.name)}, {"centroid_mm", ToJson(*c)}});
  }
  out["bones"] = bones;
  if (m.reference_posture) out["reference_posture"] = *m.reference_posture;
  if (m.source) out["source"] = *m.source;
  if (m.chains) {
    nlohmann::json chains = nlohmann::json::array();
    for (const ModelChain& c : *m.chains) chains.push_back(ChainJson(c));
    out["chains"] = chains;
  }
  return out;
}

StatusOr<Model> ModelFromJson(const nlohmann::json& document) {
  if (!document.is_object() || !document.contains("joints") || !document["joints"].is_array())
    return Invalid("a model JSON has joints");
  Model m;
  HANDKIN_ASSIGN_OR_RETURN(m.id, ReadString(document, "id"));
  HANDKIN_ASSIGN_OR_RETURN(m.hand, ReadString(document, "hand"));
  HANDKIN_ASSIGN_OR_RETURN(m.reference_posture, ReadString(document, "reference_posture"));
  HANDKIN_ASSIGN_OR_RETURN(m.source, ReadString(document, "source"));
  if (document.contains("limits")) {
    const nlohmann::json& l = document["limits"];
    if (!l.is_object()) return Invalid("limits is an object");
    HANDKIN_RETURN_IF_ERROR(ReadNumber(l, "rot_deg", &m.limits.rot_deg, "limits"));
    HANDKIN_RETURN_IF_ERROR(ReadNumber(l, "trans_mm", &m.limits.trans_mm, "limits"));
  }
  HANDKIN_ASSIGN_OR_RETURN(const std::optional<std::string> selection,
                           ReadString(document, "selection"));
  if (selection) {
    const auto rule = SelectionFromName(*selection);
    if (!rule) return Invalid("selection is limits, loocv or bic");
    m.selection = *rule;
  }
  if (document.contains("dof")) {
    if (!document["dof"].is_number_integer()) return Invalid("dof is an integer");
    m.dof = document["dof"].get<int>();
  }
  if (document.contains("postures")) {
    if (!document["postures"].is_array()) return Invalid("postures is a list of names");
    for (const auto& p : document["postures"]) {
      if (!p.is_string()) return Invalid("postures is a list of names");
      m.postures.push_back(p.get<std::string>());
    }
  }
  if (document.contains("frame"))
    HANDKIN_RETURN_IF_ERROR(FrameFromJson(document["frame"], m.frame));
  HANDKIN_RETURN_IF_ERROR(JointsFromJson(document["joints"], m));
  if (document.contains("bones")) HANDKIN_RETURN_IF_ERROR(BonesFromJson(document["bones"], m));
  if (document.contains("chains") && !document["chains"].is_null()) {
    if (!document["chains"].is_array()) return Invalid("chains is a list");
    m.chains.emplace();
    for (const auto& c : document["chains"]) {
      HANDKIN_ASSIGN_OR_RETURN(ModelChain chain, ChainFromJson(c));
      m.chains->push_back(std::move(chain));
    }
  }
  return m;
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
  if (body.contains("bootstrap_resamples")) {
    // 0: no axis uncertainty.
    HANDKIN_ASSIGN_OR_RETURN(const int64_t n, IntegerMember(body, "bootstrap_resamples", 0, 1000,
                                                            "fit-options-invalid"));
    o.bootstrap.resamples = static_cast<int>(n);
    params["bootstrap_resamples"] = o.bootstrap.resamples;
  }
  if (body.contains("selection")) {
    const auto rule = body["selection"].is_string()
                          ? SelectionFromName(body["selection"].get<std::string>())
                          : std::nullopt;
    if (!rule) return invalid("selection must be limits, loocv or bic");
    o.selection = *rule;
    params["selection"] = std::string(NameOf(*rule));
  }
  if (body.contains("outlier_test")) {
    // false: every posture counts, as the paper fits (joint_fit.h says what the test does).
    if (!body["outlier_test"].is_boolean()) return invalid("outlier_test must be true or false");
    o.joint.outliers.enabled = body["outlier_test"].get<bool>();
    params["outlier_test"] = o.joint.outliers.enabled;
  }
  if (body.contains("refine")) {
    // false: the paper's two-stage fit only (hand_fit.h's refine_selected).
    if (!body["refine"].is_boolean()) return invalid("refine must be true or false");
    o.refine_selected = body["refine"].get<bool>();
    params["refine"] = o.refine_selected;
  }
  std::string why;
  if (!o.IsValid(&why)) return invalid(why);
  if (normalized) *normalized = std::move(params);
  return o;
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
