#include "core/fitting/model.h"

#include <cmath>
#include <numeric>

#include "core/geometry/rotation.h"

namespace handkin {
namespace {

std::vector<double> Degrees(const std::vector<double>& radians) {
  std::vector<double> out;
  out.reserve(radians.size());
  for (double v : radians) out.push_back(RadToDeg(v));
  return out;
}

ModelJoint JointOf(const JointModel& m, const ModelLimits& limits) {
  ModelJoint out;
  out.joint = m.joint;
  out.fitted = m.fitted;
  if (!m.fitted) return out;
  const JointTypeFitResult& s = m.selected();
  out.pinned = m.pinned;
  out.meets_limits = m.meets_limits;
  out.axes = s.axes;
  // Only a coupled type has a coupling; the document carries none for the others.
  if (!InfoOf(s.type).coupled) out.axes.coupling = 0;
  out.coordinates = m.Coordinates();
  for (size_t r = 0; r < s.postures.size(); ++r) {
    if (s.angles[r].empty()) continue;  // the joint was not observed in this posture
    out.angles_deg[s.postures[r]] = Degrees(s.angles[r]);
    out.posture_errors[s.postures[r]] = {s.rot_error_deg[r], s.trans_error_mm[r]};
  }
  out.discrepancy = s.discrepancy;
  out.loocv = s.loocv;
  out.uncertainty = s.uncertainty;
  out.left_out = s.left_out;
  out.indistinguishable_from = m.indistinguishable_from;
  const double noise_scale = NoiseScale(m.candidates);
  for (const JointTypeFitResult& c : m.candidates) {
    const double bic = Bic(c, noise_scale);
    out.candidates.push_back({c.type,
                              c.discrepancy.rot_mean_deg <= limits.rot_deg &&
                                  c.discrepancy.trans_mean_mm <= limits.trans_mm,
                              c.discrepancy, c.loocv, c.converged,
                              static_cast<int>(c.left_out.size()),
                              std::isfinite(bic) ? std::optional<double>(bic) : std::nullopt});
  }
  return out;
}

ModelChain ChainOf(const FingerChainFit& c) {
  ModelChain out{c.finger, c.bones, c.rot_mean_deg, c.trans_mean_mm, {}};
  for (const ChainPostureFit& p : c.postures) {
    ModelChainPosture posture{p.posture, {}, p.residuals};
    for (size_t k = 0; k < c.joints.size(); ++k)
      posture.angles_deg[std::string(NameOf(c.joints[k]))] = Degrees(p.angles[k]);
    out.postures.push_back(std::move(posture));
  }
  return out;
}

}  // namespace

Model::Model() {
  for (int j = 0; j < kJointCount; ++j) joints[j].joint = static_cast<Joint>(j);
}

std::vector<JointAxis> Model::AxesInParent(Joint j) const {
  Eigen::Matrix3d to_parent;  // rows: the parent frame's axes in the scanner frame
  to_parent.row(0) = frame.radial.transpose();
  to_parent.row(1) = frame.distal.transpose();
  to_parent.row(2) = frame.radial.cross(frame.distal).transpose();
  const Eigen::Vector3d origin =
      centroids[Index(InfoOf(j).parent)].value_or(Eigen::Vector3d::Zero());
  std::vector<JointAxis> out;
  for (const JointAxis& a : joint(j).axes.axes)
    out.push_back({to_parent * a.direction, to_parent * (a.point - origin)});
  return out;
}

Model ModelOf(const HandFit& fit, const PoseSet& poses, const ModelOptions& options) {
  Model m;
  m.id = options.id;
  m.hand = options.hand;
  m.limits = fit.limits;
  m.selection = fit.selection;
  m.dof = fit.dof;
  m.postures = fit.postures;
  m.frame = fit.frame;
  for (const JointModel& j : fit.joints) m.joints[Index(j.joint)] = JointOf(j, fit.limits);
  for (const BoneInfo& b : AllBones()) m.centroids[Index(b.bone)] = poses.Centroid(b.bone);
  m.reference_posture = options.reference_posture;
  m.source = options.source;
  if (options.chains) {
    m.chains.emplace();
    for (const FingerChainFit& c : *options.chains) m.chains->push_back(ChainOf(c));
  }
  return m;
}

ModelKinematics KinematicsOf(const Model& model) {
  ModelKinematics k;
  k.centroids.fill(Eigen::Vector3d::Zero());  // Eigen leaves them uninitialised otherwise
  for (const ModelJoint& j : model.joints) {
    const int i = Index(j.joint);
    if (!j.fitted) {
      k.axes[i] = {JointType::k1a, {JointAxis{}}, 0.0};
      continue;
    }
    k.axes[i] = j.axes;
    for (JointAxis& a : k.axes[i].axes) a.direction.normalize();
    k.fitted[i] = true;
    k.uncertainty[i] = j.uncertainty;
    k.left_out[i] = j.left_out;
    for (size_t c = 0; c < j.coordinates.size(); ++c)
      k.coordinates[j.coordinates[c].name] = {j.joint, static_cast<int>(c)};
    k.joint_coordinates[i] = j.coordinates;
  }
  for (int b = 0; b < kBoneCount; ++b) {
    if (!model.centroids[b]) continue;
    k.centroids[b] = *model.centroids[b];
    k.has_centroid[b] = true;
  }
  k.frame = model.frame;
  return k;
}

}  // namespace handkin
