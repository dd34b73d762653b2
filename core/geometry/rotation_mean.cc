#include "core/geometry/rotation_mean.h"

#include <cassert>

#include "core/geometry/rotation.h"

namespace handkin {
namespace {

double WeightAt(std::span<const double> weights, size_t i) {
  return weights.empty() ? 1.0 : weights[i];
}

}  // namespace

Eigen::Matrix3d ChordalMeanRotation(std::span<const Eigen::Matrix3d> rotations,
                                    std::span<const double> weights) {
  assert(!rotations.empty());
  assert(weights.empty() || weights.size() == rotations.size());
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < rotations.size(); ++i) sum += WeightAt(weights, i) * rotations[i];
  return ProjectToRotation(sum);
}

RotationMean MeanRotation(std::span<const Eigen::Matrix3d> rotations,
                          std::span<const double> weights, const RotationMeanOptions& options) {
  RotationMean mean;
  mean.rotation = ChordalMeanRotation(rotations, weights);
  double weight_sum = 0.0;
  for (size_t i = 0; i < rotations.size(); ++i) weight_sum += WeightAt(weights, i);

  for (mean.iterations = 0; mean.iterations < options.max_iterations; ++mean.iterations) {
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < rotations.size(); ++i) {
      step +=
          WeightAt(weights, i) * RotationVectorFromMatrix(mean.rotation.transpose() * rotations[i]);
    }
    step /= weight_sum;
    mean.rotation = ProjectToRotation(mean.rotation * MatrixFromRotationVector(step));
    if (step.norm() < options.step_tolerance) {
      mean.converged = true;
      ++mean.iterations;
      break;
    }
  }
  return mean;
}

}  // namespace handkin
