#include "core/fitting/axis_conventions.h"

#include <algorithm>
#include <array>
#include <numeric>

#include "core/fitting/joint_observations.h"
#include "core/geometry/rotation.h"

namespace handkin {
namespace {

std::optional<Eigen::Vector3d> Between(const PoseSet& poses, Bone from, Bone to) {
  const auto a = poses.Centroid(from), b = poses.Centroid(to);
  if (!a || !b || (*b - *a).norm() < 1e-9) return std::nullopt;
  return (*b - *a).normalized();
}

// The ideal axis direction of each role for a bone along `d`.
std::array<Eigen::Vector3d, 3> RoleDirections(const Eigen::Vector3d& d, const HandFrame& f) {
  Eigen::Vector3d flexion = d.cross(f.palmar);
  if (flexion.norm() < 1e-6) flexion = f.radial;
  flexion.normalize();
  const Eigen::Vector3d abduction = d.cross(flexion).normalized();
  return {flexion, abduction, d};
}

// Positive rotation about `a` by the role's convention: moves d toward the palm (flexion),
// toward the radial side (abduction), right-handed about d (rotation).
bool PointsPositive(const Eigen::Vector3d& a, MotionRole role, const Eigen::Vector3d& d,
                    const HandFrame& f) {
  switch (role) {
    case MotionRole::kFlexion: return a.dot(d.cross(f.palmar)) >= 0;
    case MotionRole::kAbduction: return a.dot(d.cross(f.radial)) >= 0;
    case MotionRole::kRotation: return a.dot(d) >= 0;
  }
  return true;
}

}  // namespace

HandFrame EstimateHandFrame(const PoseSet& poses) {
  HandFrame f;
  Eigen::Vector3d distal = Eigen::Vector3d::Zero();
  for (int finger = 2; finger <= 5; ++finger) {
    const std::vector<Bone> bones = FingerBones(finger);
    if (auto d = Between(poses, bones[0], bones[1])) distal += *d;
  }
  if (distal.norm() < 1e-9) return f;
  f.distal = distal.normalized();
  std::optional<Eigen::Vector3d> ulnar_to_radial;
  for (Bone ulnar : {Bone::kMC5, Bone::kMC4, Bone::kMC3}) {
    if ((ulnar_to_radial = Between(poses, ulnar, Bone::kMC2))) break;
  }
  if (!ulnar_to_radial) return f;
  f.radial = (*ulnar_to_radial - ulnar_to_radial->dot(f.distal) * f.distal).normalized();
  f.palmar = f.radial.cross(f.distal);  // a right hand's; flipped below for a left one

  // The side the phalanges turn to: sum over finger joints and postures of the velocity the
  // measured rotation gives the distal bone's tip, projected on the palmar candidate.
  double palmar_motion = 0;
  for (const JointInfo& j : AllJoints()) {
    if (j.finger < 2 || j.kind == JointKind::kIMC) continue;
    const Eigen::Vector3d d = JointLongDirection(poses, j.joint, f);
    for (const JointObservation& row : ObserveJoint(poses, j.joint).rows) {
      palmar_motion += RotationVectorFromMatrix(row.rotation).cross(d).dot(f.palmar);
    }
  }
  if (palmar_motion < 0) f.palmar = -f.palmar;
  return f;
}

Eigen::Vector3d JointLongDirection(const PoseSet& poses, Joint joint, const HandFrame& frame) {
  const JointInfo& info = InfoOf(joint);
  if (info.kind == JointKind::kIMC) return frame.distal;
  for (Joint next : ChildJointsOf(info.child)) {
    if (auto d = Between(poses, info.child, InfoOf(next).child)) return *d;
  }
  return Between(poses, info.parent, info.child).value_or(frame.distal);
}

HandFrame JointFrame(const PoseSet& poses, Joint joint, const HandFrame& frame) {
  if (InfoOf(joint).finger != 1) return frame;
  Eigen::Vector3d palm = Eigen::Vector3d::Zero();
  int n = 0;
  for (Bone b : {Bone::kMC2, Bone::kMC3, Bone::kMC4, Bone::kMC5}) {
    if (auto c = poses.Centroid(b)) {
      palm += *c;
      ++n;
    }
  }
  const auto child = poses.Centroid(InfoOf(joint).child);
  if (n == 0 || !child) return frame;
  const Eigen::Vector3d d = JointLongDirection(poses, joint, frame);
  Eigen::Vector3d towards = palm / n - *child;
  towards -= towards.dot(d) * d;
  if (towards.norm() < 1e-6) return frame;
  HandFrame f = frame;
  f.palmar = towards.normalized();
  // The thumb's CMC abducts out of the palm's plane (palmar abduction).
  if (InfoOf(joint).kind == JointKind::kCMC) f.radial = frame.palmar;
  return f;
}

std::vector<MotionRole> OrientAxes(JointTypeFitResult& fit, const Eigen::Vector3d& long_direction,
                                   const HandFrame& frame) {
  const JointTypeInfo& info = InfoOf(fit.type);
  const std::array<Eigen::Vector3d, 3> ideal = RoleDirections(long_direction, frame);
  // A joint's first motion is flexion: a hinge flexes, a two-coordinate joint flexes and
  // abducts (in whichever order its axes come), a coupled hinge's second axis is the
  // longitudinal rotation that goes with flexion, and only three-coordinate joints rotate
  // freely. Among those roles, the assignment to axes with the largest summed |cos| wins.
  std::array<int, 3> best = {0, 1, 2};
  if (info.coupled) {
    best = {0, 2, 1};
  } else if (info.axes >= 2) {
    std::array<int, 3> roles = {0, 1, 2};
    double best_score = -1;
    do {
      if (info.axes == 2 && roles[2] != 2) continue;  // flexion and abduction only
      double score = 0;
      for (int k = 0; k < info.axes; ++k)
        score += std::abs(fit.axes.axes[k].direction.dot(ideal[roles[k]]));
      if (score > best_score + 1e-12) {
        best_score = score;
        best = roles;
      }
    } while (std::next_permutation(roles.begin(), roles.end()));
  }

  for (int k = 0; k < info.axes; ++k) {
    const auto role = static_cast<MotionRole>(best[k]);
    Eigen::Vector3d& a = fit.axes.axes[k].direction;
    if (PointsPositive(a, role, long_direction, frame)) continue;
    a = -a;
    // rot(-a, -q) = rot(a, q): negate the axis's angle. For 2cia the second axis's angle is
    // coupling * q, so flipping either axis negates the coupling, and flipping the first
    // also negates q.
    if (info.coupled) {
      fit.axes.coupling = -fit.axes.coupling;
      if (k == 0) {
        for (auto& q : fit.angles) {
          if (!q.empty()) q[0] = -q[0];
        }
      }
    } else {
      for (auto& q : fit.angles) {
        if (!q.empty()) q[k] = -q[k];
      }
    }
  }
  std::vector<MotionRole> out;
  for (int k = 0; k < info.dof; ++k) out.push_back(static_cast<MotionRole>(best[k]));
  return out;
}

}  // namespace handkin
