#include "core/fitting/joint_observations.h"

#include <algorithm>
#include <cmath>

namespace handkin {

JointObservations ObserveJoint(const PoseSet& poses, Joint joint, const WeightOptions& o) {
  JointObservations obs;
  obs.joint = joint;
  const JointInfo& info = InfoOf(joint);
  obs.parent_centroid = poses.Centroid(info.parent).value_or(Eigen::Vector3d::Zero());
  obs.child_centroid = poses.Centroid(info.child).value_or(Eigen::Vector3d::Zero());
  for (const std::string& posture : poses.postures()) {
    const BonePose* p = poses.Find(posture, info.parent);
    const BonePose* d = poses.Find(posture, info.child);
    if (!p || !d || p->discarded || d->discarded) continue;
    const RelativeMotion m = RelativeMotionOf(
        p->motion.rotation, p->motion.CentroidDisplacement(p->centroid), p->centroid,
        d->motion.rotation, d->motion.CentroidDisplacement(d->centroid), d->centroid);
    JointObservation row;
    row.posture = posture;
    row.rotation = m.rotation;
    row.displacement = m.centroid_displacement;
    if (o.use_weights) {
      const double sr_p = std::max(p->sigma_r, o.min_sigma_r),
                   sr_d = std::max(d->sigma_r, o.min_sigma_r);
      const double st_p = std::max(p->sigma_t, o.min_sigma_t),
                   st_d = std::max(d->sigma_t, o.min_sigma_t);
      row.w_r = 1.0 / (sr_p * sr_p + sr_d * sr_d);
      row.w_t = 1.0 / (st_p * st_p + st_d * st_d);
      row.parent_share_r = sr_p * sr_p * row.w_r;
    } else {
      row.w_r = std::pow(180.0 / M_PI, 2);
      row.w_t = 1.0;
    }
    obs.rows.push_back(std::move(row));
  }
  return obs;
}

JointObservations SelectRows(const JointObservations& obs, const std::vector<size_t>& rows) {
  JointObservations out = obs;
  out.rows.clear();
  for (size_t i : rows) out.rows.push_back(obs.rows[i]);
  return out;
}

}  // namespace handkin
