// Bone poses of one hand, per posture and bone: what joint fitting starts from - the output
// of registration, the phantom's truth, or the store. Its JSON codec is core/io/pose_set_json.h,
// the phantom's true poses core/phantom/truth_poses.h.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/geometry/rigid_transform.h"
#include "core/hand/topology.h"
#include "core/util/status.h"

namespace handkin {

struct BonePose {
  RigidTransform motion;                               // reference posture -> this posture
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // the bone's centroid in the reference
  double sigma_r = 0;                                  // eq. 5, radians
  double sigma_t = 0;                                  // eq. 6, mm
  bool discarded = false;
};

class PoseSet {
 public:
  // Replaces an earlier pose of the same posture and bone.
  void Add(const std::string& posture, Bone bone, const BonePose& pose);

  // In the order they were first added.
  const std::vector<std::string>& postures() const { return postures_; }
  const BonePose* Find(const std::string& posture, Bone bone) const;
  // The bone's centroid, from any of its poses.
  std::optional<Eigen::Vector3d> Centroid(Bone bone) const;
  size_t size() const { return poses_.size(); }

 private:
  std::vector<std::string> postures_;
  std::map<std::pair<std::string, Bone>, BonePose> poses_;
};

}  // namespace handkin
