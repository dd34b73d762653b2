// One correspondence-free estimate of a bone's rigid motion by parameter clustering (paper
// Section II-B; Hillenbrand 2007, Hillenbrand & Fuchs 2011).
//
//  1. Triangle shapes are drawn from the reference points X; for each, the triples of the
//     posture's points Y that are approximately congruent to it (sides within the tolerance)
//     go into a hash table keyed by the three sides and, since the points carry the dipoles'
//     directions, by the directions of the three normals in the triangle's own frame. The
//     tables are built once per bone pair (CongruentTripleTables) and shared by the repeats.
//  2. Triples of X of that shape are drawn; each looks up its congruent Y triples, and
//     Horn's three-point solution of each pair is a motion hypothesis (kept if the triangles
//     fit and their normals agree).
//  3. Each hypothesis is stored as six parameters consistent for clustering: the rotation in
//     the Haar ball (haar_ball.h) and the displacement of the bone's centroid, each scaled by
//     its bandwidth; they are counted in bins of one bandwidth.
//  4. Sampling stops once a bin holds `stop_count` hypotheses (a significant cluster) or
//     after `max_x_triples`; mean shift, started from the fullest bins, finds the density
//     maxima. A few triangle shapes are used side by side, so that the true motion collects
//     support from all of them while a partial symmetry of one shape does not.
//  5. Where a second maximum comes close to the first (a near-symmetric bone), the maxima are
//     weighed by how many of X's points they lay onto Y's (`y_distance`), and the best wins.
//     Its members' mean rotation and displacement are the estimate.
//
// Each call uses its own random subset of the subsampled points (`subset_fraction`) and its
// own few shapes from the tables, so repeats see different data. Deterministic for a given
// Rng state.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "core/geometry/rigid_transform.h"
#include "core/registration/point_distance_grid.h"
#include "core/registration/triple_point_set.h"
#include "core/util/random.h"

namespace handkin {

struct ClusteringOptions {
  double side_tolerance_mm = 0.8;    // how congruent "approximately congruent" is
  double rotation_bandwidth = 0.05;  // Haar-ball units (about 7.6 degrees near identity)
  double translation_bandwidth_mm = 2.5;
  double subset_fraction = 0.6;  // share of the subsample each estimate sees
  int max_x_triples = 300;
  int stop_count = 15;
  int shapes = 3;                  // triangle shapes used per estimate
  int table_shapes = 12;           // shapes filed per bone pair, shared by the repeats
  int max_table_triples = 6000;    // congruent Y triples filed per shape
  int max_matches_per_lookup = 8;  // Y triples tried per X triple
  int modes = 6;                   // density maxima weighed against the points
  double fit_tolerance_mm = 1.0;   // a point "lies on" Y within this distance
  double min_side_share = 0.3;     // triangle sides between these shares of the
  double max_side_share = 0.85;    // bone's extent
  bool IsValid(std::string* why) const;
};

struct ClusteringEstimate {
  RigidTransform motion;  // X -> Y
  int support = 0;        // hypotheses in the winning mode
  int hypotheses = 0;     // all hypotheses drawn
  int x_triples = 0;      // X triples tried
  double fit = 0.0;       // share of X's points laid onto Y (0..1), if weighed
};

// nullopt if no triangle shape could be drawn or no hypothesis formed (too few points).
// The congruent-triple tables of one bone pair. Immutable once built; shared by repeats that
// run concurrently.
class CongruentTripleTables {
 public:
  static CongruentTripleTables Build(const TriplePointSet& x, const TriplePointSet& y,
                                     const ClusteringOptions& options, Rng& rng);
  CongruentTripleTables();
  ~CongruentTripleTables();
  CongruentTripleTables(CongruentTripleTables&&) noexcept;
  CongruentTripleTables& operator=(CongruentTripleTables&&) noexcept;

  int shapes() const;
  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

// y_distance: the distance to Y's points (all of them, not only the subsample).
std::optional<ClusteringEstimate> EstimatePoseByClustering(
    const TriplePointSet& x, const TriplePointSet& y, const CongruentTripleTables& tables,
    const PointDistanceGrid& y_distance, const Eigen::Vector3d& centroid,
    const ClusteringOptions& options, Rng& rng);

}  // namespace handkin
