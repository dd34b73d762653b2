// What a joint's fit sees: the relative motion of its distal bone with respect to its
// proximal bone in every posture (eqs. 7-8), with the confidence weights of eqs. 12 and 16.
// Postures where either bone is missing or discarded are left out; the reference posture,
// where every relative motion is the identity, carries no information and is not included.
#pragma once

#include <string>
#include <vector>

#include "core/fitting/pose_set.h"

namespace handkin {

struct WeightOptions {
  // false: every posture weighs the same, 1 degree of rotation as much as 1 mm (Section II-F).
  bool use_weights = true;
  // Floors on the confidences, so a pose reported as exact does not take all the weight.
  double min_sigma_r = 0.00087;  // radians (0.05 degrees)
  double min_sigma_t = 0.005;    // mm
};

struct JointObservation {
  std::string posture;
  Eigen::Matrix3d rotation;      // R_r, eq. 7
  Eigen::Vector3d displacement;  // t_r, eq. 8: of the distal centroid, in the parent's frame
  double w_r = 1;                // eq. 12 (1/rad^2)
  double w_t = 1;                // eq. 16 (1/mm^2)
  // The proximal bone's share of the rotation's error variance (sigma_rp^2 w_r): its error
  // turns the distal bone about the proximal centroid, and so moves t_r with R_r.
  double parent_share_r = 0.5;
};

struct JointObservations {
  Joint joint = Joint::kMCP2;
  Eigen::Vector3d parent_centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d child_centroid = Eigen::Vector3d::Zero();  // c_d
  std::vector<JointObservation> rows;
};

// `obs` with only the given rows, in the given order (repeats allowed).
JointObservations SelectRows(const JointObservations& obs, const std::vector<size_t>& rows);

JointObservations ObserveJoint(const PoseSet& poses, Joint joint,
                               const WeightOptions& options = {});

}  // namespace handkin
