#include "core/fitting/pose_set.h"

#include <fmt/format.h>

#include <algorithm>

#include "core/geometry/rotation.h"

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

}  // namespace handkin
