#include "core/io/pose_set_json.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "core/geometry/rotation.h"
#include "core/io/json_geometry.h"

namespace handkin {

Status AddPoseSetJson(const nlohmann::json& document, PoseSet* set) {
  if (!document.is_object() || !document.contains("poses") || !document["poses"].is_array()) {
    return InvalidArgumentError("poses-invalid", "expected a document {\"poses\": [...]}");
  }
  for (const auto& p : document["poses"]) {
    if (!p.is_object() || !p.contains("posture") || !p["posture"].is_string() ||
        !p.contains("bone") || !p["bone"].is_string()) {
      return InvalidArgumentError("poses-invalid", "every pose needs a posture and a bone");
    }
    const auto bone = BoneFromName(p["bone"].get<std::string>());
    if (!bone) {
      return InvalidArgumentError("poses-invalid",
                                  fmt::format("unknown bone '{}'", p["bone"].get<std::string>()));
    }
    BonePose pose;
    HANDKIN_ASSIGN_OR_RETURN(pose.motion, MotionFromBonePoseJson(p));
    HANDKIN_ASSIGN_OR_RETURN(pose.centroid, Vector3FromJson(p["centroid_mm"]));
    if (p.contains("sigma_r_deg") && p["sigma_r_deg"].is_number())
      pose.sigma_r = DegToRad(p["sigma_r_deg"].get<double>());
    if (p.contains("sigma_t_mm") && p["sigma_t_mm"].is_number())
      pose.sigma_t = p["sigma_t_mm"].get<double>();
    if (!(pose.sigma_r >= 0) || !(pose.sigma_t >= 0)) {
      return InvalidArgumentError("poses-invalid",
                                  "sigma_r_deg and sigma_t_mm must be non-negative");
    }
    pose.discarded = p.value("status", "ok") == "discarded";
    set->Add(p["posture"].get<std::string>(), *bone, pose);
  }
  return Status::Ok();
}

nlohmann::json PoseSetJson(const PoseSet& set) {
  nlohmann::json poses = nlohmann::json::array();
  for (const std::string& posture : set.postures()) {
    for (int i = 0; i < kBoneCount; ++i) {
      const Bone bone = static_cast<Bone>(i);
      const BonePose* pose = set.Find(posture, bone);
      if (pose == nullptr) continue;
      nlohmann::json j = BonePoseJson(posture, bone, pose->motion, pose->centroid);
      j["sigma_r_deg"] = RadToDeg(pose->sigma_r);
      j["sigma_t_mm"] = pose->sigma_t;
      j["status"] = pose->discarded ? "discarded" : "ok";
      poses.push_back(std::move(j));
    }
  }
  return {{"poses", std::move(poses)}};
}

}  // namespace handkin
