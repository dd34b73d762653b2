#include "core/io/pose_json.h"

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

}  // namespace handkin
