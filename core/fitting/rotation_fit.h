// Eq. 11: the axis orientations and every posture's angles that minimise the weighted sum of
// squared angular distances between measured and modelled relative rotations,
//   sum_j w_rj angdist(R_rj, prod_k rot(a_k, q_kj))^2,
// solved with Ceres (the paper used nested Nelder-Mead): axes on manifolds that keep them
// unit (and orthonormal for orthogonal types), one block of angles per posture, eliminated
// by the Schur complement. The residual of a posture is the rotation vector of
// R_m^T R_r, whose length is the angular distance.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "core/fitting/joint_observations.h"
#include "core/kinematics/joint_type.h"

namespace handkin {

struct RotationFitOptions {
  int max_iterations = 200;
  double tolerance = 1e-12;  // function, gradient and parameter tolerances
};

struct RotationFit {
  std::vector<Eigen::Vector3d> axes;
  double coupling = 0;                 // 2cia
  std::vector<std::vector<double>> q;  // per row (radians); empty rows for skipped postures
  double cost = 0;                     // sum_j w_rj angdist^2 (radians^2)
  bool converged = false;
  int iterations = 0;
};

// Fits `type` to rows (all but row `skip`, -1 for none), from every start the type's
// descriptor proposes plus `extra_start` (if non-empty); the lowest cost wins.
RotationFit FitRotations(std::span<const JointObservation> rows, JointType type, int skip,
                         const RotationFitOptions& options,
                         const RotationFit* extra_start = nullptr);

// One fit from each start the type's descriptor proposes, in its order (for 3ona, whose
// starts are told apart only by the translations: see RefineJointly).
std::vector<RotationFit> FitRotationsFromEachStart(std::span<const JointObservation> rows,
                                                   JointType type, int skip,
                                                   const RotationFitOptions& options);

// Only the angles of one posture, the axes held: how close the model gets to a pose it was
// not fitted to (leave-one-out cross-validation) or to any new pose.
std::vector<double> FitAngles(const Eigen::Matrix3d& measured, JointType type,
                              const std::vector<Eigen::Vector3d>& axes, double coupling,
                              const std::vector<double>& start, const RotationFitOptions& options);

// The principal directions of the measured rotation vectors (helical axes), weighted by w_r,
// as the columns of an orthonormal matrix, the most spread first: the closed-form start.
Eigen::Matrix3d HelicalDirections(std::span<const JointObservation> rows, int skip = -1);

}  // namespace handkin
