#include "core/fitting/axis_uncertainty.h"

#include <algorithm>
#include <cmath>

#include "core/geometry/rotation.h"
#include "core/util/random.h"
#include "core/util/statistics.h"

namespace handkin {

bool BootstrapOptions::IsValid(std::string* why) const {
  if (resamples < 0 || resamples > 5000) {
    *why = "bootstrap resamples must lie in [0, 5000]";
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

JointObservations SelectRows(const JointObservations& obs, const std::vector<size_t>& rows) {
  JointObservations out = obs;
  out.rows.clear();
  for (size_t i : rows) out.rows.push_back(obs.rows[i]);
  return out;
}

namespace {

// The point of the line (p, d) nearest q.
Eigen::Vector3d NearestOnLine(const Eigen::Vector3d& p, const Eigen::Vector3d& d,
                              const Eigen::Vector3d& q) {
  const Eigen::Vector3d u = d.normalized();
  return p + (q - p).dot(u) * u;
}

}  // namespace

std::vector<AxisUncertainty> SummariseResamples(const JointObservations& obs,
                                                const JointTypeFitResult& fit,
                                                const std::vector<JointAxes>& resampled) {
  const Eigen::Vector3d joint_point = JointReferencePoint(obs);
  std::vector<AxisUncertainty> out;
  for (size_t k = 0; k < fit.axes.axes.size(); ++k) {
    const JointAxis& a = fit.axes.axes[k];
    const Eigen::Vector3d d = a.direction.normalized();
    const Eigen::Vector3d p = NearestOnLine(a.point, d, joint_point);
    std::vector<double> angles, distances;
    for (const JointAxes& r : resampled) {
      if (r.axes.size() != fit.axes.axes.size()) continue;
      const Eigen::Vector3d e = r.axes[k].direction.normalized();
      angles.push_back(RadToDeg(std::acos(std::clamp(std::abs(d.dot(e)), 0.0, 1.0))));
      distances.push_back((p - NearestOnLine(r.axes[k].point, e, p)).norm());
    }
    AxisUncertainty u;
    u.resamples = static_cast<int>(angles.size());
    if (!angles.empty()) {
      u.direction_deg_95 = Percentile(angles, 0.95);
      u.position_mm_95 = Percentile(distances, 0.95);
    }
    out.push_back(u);
  }
  return out;
}

}  // namespace handkin
