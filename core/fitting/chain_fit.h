// Whole-finger fits (Section II-F): the joints of one finger concatenated into a chain, and
// per posture the chain's base pose (the metacarpal's motion) and all its joint angles
// optimised together against every bone's measured pose, 1 mm of translational discrepancy
// weighing as much as 1 degree of rotational discrepancy. Per-joint fits (joint_fit.h) explain
// one bone relative to its parent; a chain explains a finger's bones in the scanner frame,
// so its residuals are what a user of the model sees when posing a whole finger. Every posture
// is fitted, those a joint's outlier test left out too: the chains measure how well the model
// explains the data, wrong poses included (as the MRI-MoCap comparison does).
#pragma once

#include <string>
#include <vector>

#include "core/fitting/hand_fit.h"
#include "core/fitting/pose_set.h"
#include "core/util/parallel.h"

namespace handkin {

struct ChainFitOptions {
  double deg_per_mm = 1.0;  // the weight of 1 mm against 1 degree
  int max_iterations = 100;
};

struct BoneResidual {
  Bone bone = Bone::kMC2;
  double rot_deg = 0;
  double trans_mm = 0;  // of the bone's centroid
};

struct ChainPostureFit {
  std::string posture;
  RigidTransform base;                      // the metacarpal's modelled motion
  std::vector<std::vector<double>> angles;  // per joint of the chain, radians
  std::vector<BoneResidual> residuals;      // per bone of the chain
  bool converged = false;
};

struct FingerChainFit {
  int finger = 2;
  std::vector<Bone> bones;                // metacarpal first
  std::vector<Joint> joints;              // joints[k] moves bones[k + 1]
  std::vector<ChainPostureFit> postures;  // where every bone of the finger was measured
  double rot_mean_deg = 0;                // over bones and postures
  double trans_mean_mm = 0;
};

// Fingers 1 (thumb) to 5 with the model's selected joint types, started from the per-joint
// angles; one work item per finger. Fingers whose joints were not all fitted are left out.
std::vector<FingerChainFit> FitFingerChains(const HandFit& model, const PoseSet& poses,
                                            const ChainFitOptions& options, ParallelFor& parallel);

}  // namespace handkin
