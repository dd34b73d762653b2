#include "core/io/pose_json.h"

#include <fmt/format.h>

#include <string_view>

#include "core/geometry/rotation.h"
#include "core/io/json_geometry.h"

namespace handkin {

nlohmann::json PoseEstimateJson(const BonePoseEstimate& e) {
  nlohmann::json j = BonePoseJson(e.posture, e.bone, e.motion, e.centroid);
  j["sigma_r_deg"] = RadToDeg(e.sigma_r);
  j["sigma_t_mm"] = e.sigma_t;
  j["repeats"] = e.repeats;
  nlohmann::json clusters = nlohmann::json::array();
  for (const PoseCluster& c : e.clusters) {
    const Eigen::Vector4d q = QuaternionFromMatrix(c.rotation);
    clusters.push_back({{"size", c.size},
                        {"quaternion", {q[0], q[1], q[2], q[3]}},
                        {"translation_mm", ToJson(c.displacement)},
                        {"sigma_r_deg", RadToDeg(c.sigma_r)},
                        {"sigma_t_mm", c.sigma_t},
                        {"spread_deg", RadToDeg(c.spread_r)}});
  }
  j["clusters"] = clusters;
  j["chosen_cluster"] = e.chosen_cluster;
  j["status"] = std::string(NameOf(e.status));
  j["flags"] = e.flags;
  j["notes"] = e.notes;
  j["review_priority"] = e.review_priority;
  j["path"] = e.path;
  j["refined"] = e.refined;
  if (e.refinement) {
    j["refinement"] = {{"iterations", e.refinement->iterations},
                       {"converged", e.refinement->converged},
                       {"rms_mm", e.refinement->rms_mm},
                       {"initial_rms_mm", e.refinement->initial_rms_mm},
                       {"pairs", e.refinement->pairs},
                       {"moved_deg", RadToDeg(AngDist(e.refinement->motion.rotation,
                                                      e.clustered_motion.rotation))}};
  }
  return j;
}

StatusOr<nlohmann::json> ReviewPose(const nlohmann::json& pose, const nlohmann::json& review) {
  const auto invalid = [](std::string why) {
    return InvalidArgumentError("review-invalid", std::move(why));
  };
  if (!review.is_object() || review.size() != 1) {
    return invalid(R"(a review is {"cluster": k} or {"discard": true|false})");
  }
  nlohmann::json out = pose;
  if (!out.contains("flags") || !out["flags"].is_array()) out["flags"] = nlohmann::json::array();
  const auto has_flag = [&](std::string_view flag) {
    for (const auto& f : out["flags"])
      if (f.is_string() && f.get<std::string>() == flag) return true;
    return false;
  };
  // A person has decided: the pose is no longer waiting for review, and says so once.
  const auto decided = [&](const char* flag) {
    if (!has_flag(flag)) out["flags"].push_back(flag);
    out["review_priority"] = 0;
  };
  if (review.contains("discard")) {
    if (!review["discard"].is_boolean()) return invalid("discard must be true or false");
    const bool discard = review["discard"].get<bool>();
    // Registration found no motion for these: there is nothing to take back, only a cluster
    // to choose.
    if (!discard &&
        (has_flag("no-points") || has_flag("no-estimate") || has_flag("cluster-too-small"))) {
      return invalid(R"(registration found no pose to keep here: choose a cluster {"cluster": k})");
    }
    out["status"] = discard ? "discarded" : "reviewed";
    decided(discard ? "discarded-by-review" : "reviewed");
    return out;
  }
  if (!review.contains("cluster") || !review["cluster"].is_number_integer()) {
    return invalid(R"(a review is {"cluster": k} or {"discard": true|false})");
  }
  const int64_t k = review["cluster"].get<int64_t>();
  if (!pose.contains("clusters") || !pose["clusters"].is_array() || k < 0 ||
      k >= static_cast<int64_t>(pose["clusters"].size())) {
    return invalid(fmt::format("cluster {} does not exist for this pose", k));
  }
  const nlohmann::json& c = pose["clusters"][static_cast<size_t>(k)];
  if (!c.contains("quaternion") || !c["quaternion"].is_array() || c["quaternion"].size() != 4) {
    return invalid("the cluster has no quaternion");
  }
  const Eigen::Vector4d q(c["quaternion"][0].get<double>(), c["quaternion"][1].get<double>(),
                          c["quaternion"][2].get<double>(), c["quaternion"][3].get<double>());
  HANDKIN_ASSIGN_OR_RETURN(const Eigen::Vector3d displacement,
                           Vector3FromJson(c["translation_mm"]));
  HANDKIN_ASSIGN_OR_RETURN(const Eigen::Vector3d centroid, Vector3FromJson(pose["centroid_mm"]));
  const RigidTransform motion = RigidTransform::FromCentroidDisplacement(
      MatrixFromQuaternion(q.normalized()), displacement, centroid);
  const nlohmann::json geometry = BonePoseJson(
      pose.value("posture", ""), *BoneFromName(pose.value("bone", "MC2")), motion, centroid);
  for (const char* key : {"rotation", "quaternion", "translation_mm"}) out[key] = geometry[key];
  if (c.contains("sigma_r_deg")) out["sigma_r_deg"] = c["sigma_r_deg"];
  if (c.contains("sigma_t_mm")) out["sigma_t_mm"] = c["sigma_t_mm"];
  out["chosen_cluster"] = k;
  out["status"] = "reviewed";
  out["refined"] = false;  // the cluster's mean, as a person chose it
  decided("reviewed");
  return out;
}

}  // namespace handkin
