// The structure point triples are drawn from: a fixed random subsample of a bone's points
// and, for each of them, all others sorted by distance, so that "the points at distance
// d +- tol from p" is a binary search. Built once per bone and posture.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "core/registration/bone_points.h"

namespace handkin {

class TriplePointSet {
 public:
  struct Neighbour {
    float distance;
    uint32_t index;
  };

  // Up to `subsample` points (all if fewer), drawn with `seed`.
  static TriplePointSet Build(const BonePoints& points, int subsample, uint64_t seed);

  int size() const { return static_cast<int>(points_.size()); }
  const Eigen::Vector3d& point(int i) const { return points_[i]; }
  const Eigen::Vector3d& normal(int i) const { return normals_[i]; }
  // The point as three floats, for inner loops.
  const float* xyz(int i) const { return &xyz_[3 * static_cast<size_t>(i)]; }
  // The largest distance between two points of the subsample.
  double extent() const { return extent_; }
  // Standard deviations of the points along their principal axes, largest first.
  const Eigen::Vector3d& principal_sigma() const { return sigma_; }

  // The other points whose distance from point i lies in [d - tol, d + tol] (to 0.05 mm: the
  // lists are sorted by 0.05 mm bins).
  std::span<const Neighbour> Shell(int i, double d, double tol) const;

 private:
  std::vector<Eigen::Vector3d> points_;
  std::vector<Eigen::Vector3d> normals_;
  std::vector<float> xyz_;
  std::vector<Neighbour> neighbours_;  // size() - 1 per point, by distance
  double extent_ = 0.0;
  Eigen::Vector3d sigma_ = Eigen::Vector3d::Zero();
};

}  // namespace handkin
