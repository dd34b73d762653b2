// Bone poses of one hand, per posture and bone: what joint fitting starts from - the output
// of registration (pose JSON), the phantom's truth, or the store.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/geometry/rigid_transform.h"
#include "core/hand/topology.h"
#include "core/util/status.h"

namespace handkin {

struct PhantomTruth;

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

  // DESIGN.md's pose JSON: {"poses": [...]} (several documents may be merged by calling this
  // repeatedly). Poses with status "discarded" are kept as discarded.
  Status AddJson(const nlohmann::json& document);

  // The same document back: every pose with its rotation, centroid displacement, centroid,
  // sigmas and status.
  nlohmann::json ToJson() const;

  // The phantom's true poses (every posture but the reference), with the given confidences.
  static PoseSet FromTruth(const PhantomTruth& truth, double sigma_r = 0, double sigma_t = 0);
  // The true poses as a registration would measure them: every pose turned about its
  // centroid by an isotropic random rotation with RMS angle sigma_r (radians) and its centroid
  // moved by an isotropic random displacement with RMS length sigma_t (mm); those sigmas are
  // recorded as the poses' confidences. Deterministic for a seed.
  static PoseSet NoisyFromTruth(const PhantomTruth& truth, double sigma_r, double sigma_t,
                                uint64_t seed);

 private:
  std::vector<std::string> postures_;
  std::map<std::pair<std::string, Bone>, BonePose> poses_;
};

}  // namespace handkin
