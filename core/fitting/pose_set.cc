#include "core/fitting/pose_set.h"

#include <fmt/format.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "core/geometry/rotation.h"
#include "core/io/json_geometry.h"
#include "core/phantom/phantom.h"
#include "core/util/random.h"

namespace handkin {

void PoseSet::Add(const std::string& posture, Bone bone, const BonePose& pose) {
  if (std::find(postures_.begin(), postures_.end(), posture) == postures_.end())
    postures_.push_back(posture);
  poses_[{posture, bone}] = pose;
}

const BonePose* PoseSet::Find(const std::string& posture, Bone bone) const {
  const auto it = poses_.find({posture, bone});
  return it == poses_.end() ? nullptr : &it->second;
}

std::optional<Eigen::Vector3d> PoseSet::Centroid(Bone bone) const {
  for (const auto& [key, pose] : poses_) {
    if (key.second == bone) return pose.centroid;
  }
  return std::nullopt;
}

Status PoseSet::AddJson(const nlohmann::json& document) {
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
    Add(p["posture"].get<std::string>(), *bone, pose);
  }
  return Status::Ok();
}

PoseSet PoseSet::FromTruth(const PhantomTruth& truth, double sigma_r, double sigma_t) {
  PoseSet s;
  for (size_t p = 1; p < truth.postures.size(); ++p) {
    for (Bone b : truth.bones) {
      BonePose pose;
      pose.motion = truth.postures[p].poses[Index(b)];
      pose.centroid = truth.centroids[Index(b)];
      pose.sigma_r = sigma_r;
      pose.sigma_t = sigma_t;
      s.Add(truth.postures[p].name, b, pose);
    }
  }
  return s;
}

nlohmann::json PoseSet::ToJson() const {
  nlohmann::json poses = nlohmann::json::array();
  for (const std::string& posture : postures_) {
    for (const auto& [key, pose] : poses_) {
      if (key.first != posture) continue;
      nlohmann::json j = BonePoseJson(posture, key.second, pose.motion, pose.centroid);
      j["sigma_r_deg"] = RadToDeg(pose.sigma_r);
      j["sigma_t_mm"] = pose.sigma_t;
      j["status"] = pose.discarded ? "discarded" : "ok";
      poses.push_back(std::move(j));
    }
  }
  return {{"poses", std::move(poses)}};
}

PoseSet PoseSet::NoisyFromTruth(const PhantomTruth& truth, double sigma_r, double sigma_t,
                                uint64_t seed) {
  PoseSet s = FromTruth(truth, sigma_r, sigma_t);
  Rng rng(seed);
  // Per component sigma / sqrt(3): the RMS of the vector's length is sigma.
  const auto noise = [&rng](double sigma) -> Eigen::Vector3d {
    const double c = sigma / std::sqrt(3.0);
    const double x = rng.Normal() * c, y = rng.Normal() * c, z = rng.Normal() * c;
    return {x, y, z};
  };
  for (const std::string& posture : s.postures_) {
    for (Bone b : truth.bones) {
      BonePose& pose = s.poses_.at({posture, b});
      const Eigen::Matrix3d r = MatrixFromRotationVector(noise(sigma_r)) * pose.motion.rotation;
      const Eigen::Vector3d t = pose.motion.CentroidDisplacement(pose.centroid) + noise(sigma_t);
      pose.motion = RigidTransform::FromCentroidDisplacement(r, t, pose.centroid);
    }
  }
  return s;
}

}  // namespace handkin
