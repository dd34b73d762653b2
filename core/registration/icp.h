// Local refinement of a bone's motion: trimmed point-to-plane ICP (Chen & Medioni 1992;
// trimmed after Chetverikov et al. 2002).
//
// From the clustering estimate, each reference point is paired with its nearest posture
// point; pairs farther than `max_pair_distance_mm` are dropped, then all but the
// `keep_fraction` closest (by their distance along the posture point's normal) - so missing
// slabs, banding edges and other partial mismatches do not pull. The linearised
// point-to-plane problem is solved exactly for the six motion parameters, the kept pairs
// weighed by a robust (Tukey) weight of their residuals; repeat until the step is tiny.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/geometry/rigid_transform.h"

namespace handkin {

struct IcpOptions {
  int max_iterations = 40;
  double keep_fraction = 0.9;
  // Pairs farther apart are dropped. The limit starts at start_factor times this and shrinks
  // to it over the first iterations, so a start a few degrees off still finds its pairs.
  double max_pair_distance_mm = 1.5;
  double start_factor = 3.0;
  // Reference points are taken at a stride of (their count / this), rounded down: between
  // this many and twice as many are used. Rounding up instead (never more than this) cost
  // accuracy: registration_bench's median 0.261 -> 0.277 deg on seed 11 at 0.38 mm.
  int max_source_points = 2500;
  int normal_neighbours = 12;    // for the posture points' PCA normals
  // Each iteration weighs the kept pairs by Tukey's biweight of their residuals, zero beyond
  // this many robust standard deviations (1.4826 x the median absolute residual of the kept
  // pairs; 4.685 is the usual width, about 95 % efficient for Gaussian noise - taken after
  // trimming, the scale is some 10 % low); 0: plain least squares. Trimming drops scattered
  // outliers; a coherent patch of points displaced together (an image edge moved by a dark
  // banding stripe along a small bone) is too many to trim and pulls a plain fit round
  // (registration_bench, 20-posture phantom: the distal phalanges' p90 3.18 -> 2.33 deg at
  // 0.38 mm, 3.18 -> 2.90 at 0.76 mm; figures per grid in the README).
  double robust_width = 4.685;
  bool IsValid(std::string* why) const;
};

struct IcpResult {
  RigidTransform motion;
  int iterations = 0;
  bool converged = false;
  double rms_mm = 0;          // point-to-plane residual of the kept pairs, at the end
  double initial_rms_mm = 0;  // the same measure at the start, with the final pair limit
  int pairs = 0;              // kept pairs in the last iteration
};

// The posture's points, indexed once for any number of refinements. Normals are computed as
// refinements need them, so one IcpTarget must not refine from two threads at once.
class IcpTarget {
 public:
  IcpTarget(std::span<const Eigen::Vector3d> points, int normal_neighbours);
  ~IcpTarget();
  IcpTarget(IcpTarget&&) noexcept;
  IcpTarget& operator=(IcpTarget&&) noexcept;

  IcpResult Refine(std::span<const Eigen::Vector3d> source, const RigidTransform& initial,
                   const IcpOptions& options) const;  // const for callers; fills the normal cache

 private:
  struct Index;
  std::unique_ptr<Index> index_;
};

}  // namespace handkin
