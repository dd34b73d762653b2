#include "core/fitting/axis_uncertainty.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/geometry/rotation.h"
#include "core/kinematics/joint_type.h"
#include "core/util/random.h"
#include "core/util/statistics.h"

namespace handkin {

bool BootstrapOptions::IsValid(std::string* why) const {
  if (resamples < 0 || resamples > 5000 || min_postures < 3) {
    *why = "bootstrap resamples must lie in [0, 5000], its minimum of postures be >= 3";
    return false;
  }
  return true;
}

std::vector<size_t> ResampleRows(size_t rows, const BootstrapOptions& o, Joint joint, int r) {
  Rng rng(MixSeed(MixSeed(o.seed, 0xB0075u + static_cast<uint64_t>(Index(joint))),
                  static_cast<uint64_t>(r)));
  std::vector<size_t> out(rows);
  for (size_t& i : out) i = static_cast<size_t>(rng.UniformInt(rows));
  return out;
}

namespace {

// The refit's axes in the order that matches the full fit's best (the largest sum of |cos|):
// a refit started afresh may come back with its free axes in another order where the data
// tells them apart poorly. A coupled type's second axis belongs to its first: kept in order.
std::vector<JointAxis> Matched(const JointAxes& fit, const JointAxes& refit) {
  if (InfoOf(fit.type).coupled) return refit.axes;
  std::vector<size_t> order(refit.axes.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::vector<size_t> best = order;
  double best_score = -1;
  do {
    double score = 0;
    for (size_t k = 0; k < order.size(); ++k)
      score += std::abs(
          fit.axes[k].direction.normalized().dot(refit.axes[order[k]].direction.normalized()));
    if (score > best_score) {
      best_score = score;
      best = order;
    }
  } while (std::next_permutation(order.begin(), order.end()));
  std::vector<JointAxis> out;
  for (size_t k : best) out.push_back(refit.axes[k]);
  return out;
}

}  // namespace

std::vector<AxisUncertainty> SummariseResamples(const JointObservations& obs,
                                                const JointTypeFitResult& fit,
                                                const std::vector<JointAxes>& resampled) {
  const Eigen::Vector3d joint_point = JointReferencePoint(obs);
  std::vector<std::vector<JointAxis>> matched;
  for (const JointAxes& r : resampled)
    if (r.axes.size() == fit.axes.axes.size()) matched.push_back(Matched(fit.axes, r));
  std::vector<AxisUncertainty> out;
  for (size_t k = 0; k < fit.axes.axes.size(); ++k) {
    const JointAxis& a = fit.axes.axes[k];
    std::vector<double> angles, distances;
    for (const std::vector<JointAxis>& r : matched) {
      angles.push_back(RadToDeg(AxisAngle(a.direction, r[k].direction)));  // sign ignored
      // The refit's line, seen from the full fit's axis point nearest the joint.
      distances.push_back(AxisOffsetNear(r[k], a, joint_point));
    }
    AxisUncertainty u;
    u.resamples = static_cast<int>(angles.size());
    // Nothing to say is not "known exactly": NaN, written as null.
    u.direction_deg_95 = angles.empty() ? NAN : Percentile(angles, 0.95);
    u.position_mm_95 = angles.empty() ? NAN : Percentile(distances, 0.95);
    out.push_back(u);
  }
  return out;
}

}  // namespace handkin
