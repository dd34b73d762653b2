#include "core/phantom/truth_poses.h"

#include <cmath>

#include "core/geometry/rotation.h"
#include "core/util/random.h"

namespace handkin {

PoseSet TruthPoses(const PhantomTruth& truth, double sigma_r, double sigma_t) {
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

PoseSet NoisyTruthPoses(const PhantomTruth& truth, double sigma_r, double sigma_t, uint64_t seed) {
  const PoseSet exact = TruthPoses(truth, sigma_r, sigma_t);
  PoseSet s;
  Rng rng(seed);
  // Per component sigma / sqrt(3): the RMS of the vector's length is sigma.
  const auto noise = [&rng](double sigma) -> Eigen::Vector3d {
    const double c = sigma / std::sqrt(3.0);
    const double x = rng.Normal() * c, y = rng.Normal() * c, z = rng.Normal() * c;
    return {x, y, z};
  };
  for (const std::string& posture : exact.postures()) {
    for (Bone b : truth.bones) {
      BonePose pose = *exact.Find(posture, b);
      const Eigen::Matrix3d r = MatrixFromRotationVector(noise(sigma_r)) * pose.motion.rotation;
      const Eigen::Vector3d t = pose.motion.CentroidDisplacement(pose.centroid) + noise(sigma_t);
      pose.motion = RigidTransform::FromCentroidDisplacement(r, t, pose.centroid);
      s.Add(posture, b, pose);
    }
  }
  return s;
}

}  // namespace handkin
