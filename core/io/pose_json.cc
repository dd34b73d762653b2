#include "core/io/pose_json.h"

#include <fmt/format.h>

#include <string_view>

#include "core/geometry/rotation.h"
#include "core/io/json_geometry.h"

namespace handkin {
namespace {

Status Invalid(std::string why) {
  return InvalidArgumentError("poses-invalid", std::move(why));
}

nlohmann::json QuaternionJson(const Eigen::Matrix3d& rotation) {
  const Eigen::Vector4d q = QuaternionFromMatrix(rotation);
  return {q[0], q[1], q[2], q[3]};
}

StatusOr<Eigen::Matrix3d> RotationFromQuaternionJson(const nlohmann::json& q) {
  if (!q.is_array() || q.size() != 4) return Invalid("a quaternion is [w, x, y, z]");
  Eigen::Vector4d v;
  for (int i = 0; i < 4; ++i) {
    if (!q[i].is_number()) return Invalid("a quaternion is [w, x, y, z]");
    v[i] = q[i].get<double>();
  }
  if (!(v.norm() > 1e-9) || !v.allFinite()) return Invalid("a quaternion of zero length");
  return MatrixFromQuaternion(v.normalized());
}

// A geometry member's error, named as the pose document's.
template <typename T>
StatusOr<T> AsPose(StatusOr<T> v) {
  if (!v.ok()) return Invalid(std::string(v.status().message()));
  return v;
}

// `key` as a number (absent: `out` unchanged).
template <typename T>
Status Read(const nlohmann::json& j, const char* key, T* out) {
  if (!j.contains(key) || j[key].is_null()) return Status::Ok();
  if constexpr (std::is_same_v<T, bool>) {
    if (!j[key].is_boolean()) return Invalid(fmt::format("{} must be true or false", key));
  } else if constexpr (std::is_integral_v<T>) {
    if (!j[key].is_number_integer()) return Invalid(fmt::format("{} must be an integer", key));
  } else {
    if (!j[key].is_number()) return Invalid(fmt::format("{} must be a number", key));
  }
  *out = j[key].get<T>();
  return Status::Ok();
}

Status ReadStrings(const nlohmann::json& j, const char* key, std::vector<std::string>* out) {
  if (!j.contains(key) || j[key].is_null()) return Status::Ok();
  if (!j[key].is_array()) return Invalid(fmt::format("{} is a list of strings", key));
  for (const auto& s : j[key]) {
    if (!s.is_string()) return Invalid(fmt::format("{} is a list of strings", key));
    out->push_back(s.get<std::string>());
  }
  return Status::Ok();
}

StatusOr<PoseCluster> ClusterFromJson(const nlohmann::json& c) {
  if (!c.is_object()) return Invalid("a cluster is an object");
  PoseCluster out;
  HANDKIN_RETURN_IF_ERROR(Read(c, "size", &out.size));
  HANDKIN_ASSIGN_OR_RETURN(out.rotation,
                           RotationFromQuaternionJson(c.value("quaternion", nlohmann::json())));
  HANDKIN_ASSIGN_OR_RETURN(out.displacement,
                           AsPose(Vector3FromJson(c.value("translation_mm", nlohmann::json()))));
  double sigma_r_deg = 0, spread_deg = 0;
  HANDKIN_RETURN_IF_ERROR(Read(c, "sigma_r_deg", &sigma_r_deg));
  HANDKIN_RETURN_IF_ERROR(Read(c, "sigma_t_mm", &out.sigma_t));
  HANDKIN_RETURN_IF_ERROR(Read(c, "spread_deg", &spread_deg));
  out.sigma_r = DegToRad(sigma_r_deg);
  out.spread_r = DegToRad(spread_deg);
  return out;
}

StatusOr<RefinementSummary> RefinementFromJson(const nlohmann::json& r) {
  if (!r.is_object()) return Invalid("refinement is an object");
  RefinementSummary out;
  HANDKIN_RETURN_IF_ERROR(Read(r, "iterations", &out.iterations));
  HANDKIN_RETURN_IF_ERROR(Read(r, "converged", &out.converged));
  HANDKIN_RETURN_IF_ERROR(Read(r, "rms_mm", &out.rms_mm));
  HANDKIN_RETURN_IF_ERROR(Read(r, "initial_rms_mm", &out.initial_rms_mm));
  HANDKIN_RETURN_IF_ERROR(Read(r, "pairs", &out.pairs));
  HANDKIN_RETURN_IF_ERROR(Read(r, "moved_deg", &out.moved_deg));
  return out;
}

}  // namespace

nlohmann::json PoseRecordJson(const PoseRecord& p) {
  nlohmann::json j = BonePoseJson(p.posture, p.bone, p.motion, p.centroid);
  j["sigma_r_deg"] = p.sigma_r_deg;
  j["sigma_t_mm"] = p.sigma_t;
  j["repeats"] = p.repeats;
  nlohmann::json clusters = nlohmann::json::array();
  for (const PoseCluster& c : p.clusters) {
    clusters.push_back({{"size", c.size},
                        {"quaternion", QuaternionJson(c.rotation)},
                        {"translation_mm", ToJson(c.displacement)},
                        {"sigma_r_deg", RadToDeg(c.sigma_r)},
                        {"sigma_t_mm", c.sigma_t},
                        {"spread_deg", RadToDeg(c.spread_r)}});
  }
  j["clusters"] = clusters;
  j["chosen_cluster"] = p.chosen_cluster;
  j["status"] = std::string(NameOf(p.status));
  j["flags"] = p.flags;
  j["notes"] = p.notes;
  j["review_priority"] = p.review_priority;
  j["path"] = p.path;
  j["refined"] = p.refined;
  if (p.refinement) {
    j["refinement"] = {
        {"iterations", p.refinement->iterations}, {"converged", p.refinement->converged},
        {"rms_mm", p.refinement->rms_mm},         {"initial_rms_mm", p.refinement->initial_rms_mm},
        {"pairs", p.refinement->pairs},           {"moved_deg", p.refinement->moved_deg}};
  }
  return j;
}

StatusOr<PoseRecord> PoseRecordFromJson(const nlohmann::json& j) {
  if (!j.is_object() || !j.contains("posture") || !j["posture"].is_string() ||
      !j.contains("bone") || !j["bone"].is_string())
    return Invalid("every pose needs a posture and a bone");
  PoseRecord p;
  p.posture = j["posture"].get<std::string>();
  const auto bone = BoneFromName(j["bone"].get<std::string>());
  if (!bone) return Invalid(fmt::format("unknown bone '{}'", j["bone"].get<std::string>()));
  p.bone = *bone;
  HANDKIN_ASSIGN_OR_RETURN(p.motion, AsPose(MotionFromBonePoseJson(j)));
  HANDKIN_ASSIGN_OR_RETURN(p.centroid,
                           AsPose(Vector3FromJson(j.value("centroid_mm", nlohmann::json()))));
  HANDKIN_RETURN_IF_ERROR(Read(j, "sigma_r_deg", &p.sigma_r_deg));
  HANDKIN_RETURN_IF_ERROR(Read(j, "sigma_t_mm", &p.sigma_t));
  if (!(p.sigma_r_deg >= 0) || !(p.sigma_t >= 0))
    return Invalid("sigma_r_deg and sigma_t_mm must be non-negative");
  HANDKIN_RETURN_IF_ERROR(Read(j, "repeats", &p.repeats));
  if (j.contains("clusters") && !j["clusters"].is_null()) {
    if (!j["clusters"].is_array()) return Invalid("clusters is a list");
    for (const auto& c : j["clusters"]) {
      HANDKIN_ASSIGN_OR_RETURN(PoseCluster cluster, ClusterFromJson(c));
      p.clusters.push_back(cluster);
    }
  }
  HANDKIN_RETURN_IF_ERROR(Read(j, "chosen_cluster", &p.chosen_cluster));
  if (j.contains("status")) {
    const auto status =
        j["status"].is_string() ? PoseStatusFromName(j["status"].get<std::string>()) : std::nullopt;
    if (!status) return Invalid("status is ok, flagged, discarded or reviewed");
    p.status = *status;
  }
  HANDKIN_RETURN_IF_ERROR(ReadStrings(j, "flags", &p.flags));
  HANDKIN_RETURN_IF_ERROR(ReadStrings(j, "notes", &p.notes));
  HANDKIN_RETURN_IF_ERROR(Read(j, "review_priority", &p.review_priority));
  if (j.contains("path")) {
    if (!j["path"].is_string()) return Invalid("path must be a string");
    p.path = j["path"].get<std::string>();
  }
  HANDKIN_RETURN_IF_ERROR(Read(j, "refined", &p.refined));
  if (j.contains("refinement") && !j["refinement"].is_null()) {
    HANDKIN_ASSIGN_OR_RETURN(p.refinement, RefinementFromJson(j["refinement"]));
  }
  return p;
}

StatusOr<PoseReview> PoseReviewFromJson(const nlohmann::json& review) {
  const auto invalid = [](std::string why) {
    return InvalidArgumentError("review-invalid", std::move(why));
  };
  if (!review.is_object() || review.size() != 1)
    return invalid(R"(a review is {"cluster": k} or {"discard": true|false})");
  PoseReview out;
  if (review.contains("discard")) {
    if (!review["discard"].is_boolean()) return invalid("discard must be true or false");
    out.discard = review["discard"].get<bool>();
    return out;
  }
  if (!review.contains("cluster") || !review["cluster"].is_number_integer())
    return invalid(R"(a review is {"cluster": k} or {"discard": true|false})");
  out.cluster = review["cluster"].get<int64_t>();
  return out;
}

StatusOr<nlohmann::json> ReviewPoseDocument(const nlohmann::json& stored,
                                            const PoseReview& review) {
  HANDKIN_ASSIGN_OR_RETURN(const PoseRecord pose, PoseRecordFromJson(stored));
  HANDKIN_ASSIGN_OR_RETURN(const PoseRecord reviewed, ReviewPose(pose, review));
  nlohmann::json out = stored;
  out["status"] = std::string(NameOf(reviewed.status));
  out["flags"] = reviewed.flags;
  out["review_priority"] = reviewed.review_priority;
  if (review.cluster) {
    const nlohmann::json geometry =
        BonePoseJson(reviewed.posture, reviewed.bone, reviewed.motion, reviewed.centroid);
    for (const char* key : {"rotation", "quaternion", "translation_mm"}) out[key] = geometry[key];
    const nlohmann::json& c = stored["clusters"][static_cast<size_t>(*review.cluster)];
    for (const char* key : {"sigma_r_deg", "sigma_t_mm"})
      if (c.contains(key)) out[key] = c[key];
    out["chosen_cluster"] = reviewed.chosen_cluster;
    out["refined"] = reviewed.refined;
  }
  return out;
}

}  // namespace handkin
