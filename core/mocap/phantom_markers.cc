#include "core/mocap/phantom_markers.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <cmath>
#include <optional>
#include <random>

#include "core/fitting/axis_conventions.h"
#include "core/fitting/pose_set.h"
#include "core/phantom/truth_poses.h"

namespace handkin {
namespace {

struct Marker {
  Bone bone;                   // the bone it rides on
  std::optional<Joint> joint;  // whose flexion moves the skin under it (none for MC2)
  Eigen::Vector3d at;          // reference posture, scanner frame (mm)
  Eigen::Vector3d slide;       // unit direction of its skin artefact
  std::string name;
};

Eigen::Vector3d LongAxis(const PhantomTruth& truth, Bone b) {
  const Eigen::Vector3d c = truth.centroids[Index(b)];
  const std::vector<Joint> children = ChildJointsOf(b);
  for (Joint j : children) {
    const Bone child = InfoOf(j).child;
    if (InfoOf(child).finger == InfoOf(b).finger)
      return (truth.centroids[Index(child)] - c).normalized();
  }
  if (const auto up = ParentJointOf(b))
    return (c - truth.centroids[Index(InfoOf(*up).parent)]).normalized();
  return Eigen::Vector3d::UnitY();
}

}  // namespace

bool PhantomMarkerOptions::IsValid(std::string* why) const {
  if (!(skin_artefact_mm >= 0 && skin_artefact_mm <= 50)) {
    *why = "skin_artefact_mm must lie in [0, 50]";
    return false;
  }
  if (!(noise_mm >= 0 && noise_mm <= 10)) {
    *why = "noise_mm must lie in [0, 10]";
    return false;
  }
  if (!(rate_hz > 0)) {
    *why = "rate_hz must be positive";
    return false;
  }
  return true;
}

StatusOr<MarkerTrajectories> SimulatePhantomMarkers(const PhantomTruth& truth,
                                                    const PhantomMarkerOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgumentError("markers-options-invalid", why);
  if (truth.postures.empty()) return InvalidArgumentError("truth-invalid", "no postures");
  const HandFrame hand = EstimateHandFrame(TruthPoses(truth));
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(-1, 1);
  std::normal_distribution<double> noise(0, options.noise_mm);

  std::vector<Marker> markers;
  for (Bone b : truth.bones) {
    if (b == Bone::kMC3 || b == Bone::kMC5) continue;  // the palm rides on MC4
    const bool palm = b == Bone::kMC4;
    const Eigen::Vector3d u = LongAxis(truth, b);
    Eigen::Vector3d dorsal = -(hand.palmar - hand.palmar.dot(u) * u);
    dorsal.normalize();
    const Eigen::Vector3d lateral = u.cross(dorsal);
    // Spread along the bone and across it (7 and 5 mm on a phalanx, about what fits on a
    // finger segment), so the triple is far from collinear.
    const double along = palm ? 15.0 : 7.0, across = palm ? 10.0 : 5.0;
    const std::array<Eigen::Vector3d, 3> offsets = {-along * u, along * u, across * lateral};
    const auto up = ParentJointOf(b);
    for (int k = 0; k < 3; ++k) {
      Marker m;
      m.bone = b;
      m.joint = up;
      m.at = truth.centroids[Index(b)] + options.skin_height_mm * dorsal + offsets[k];
      m.slide = (u * (unit(rng) < 0 ? -1.0 : 1.0) + 0.3 * unit(rng) * lateral).normalized();
      m.name = fmt::format("{}_{}", palm ? "PALM" : std::string(NameOf(b)), k + 1);
      markers.push_back(m);
    }
  }
  MarkerTrajectories out;
  out.rate_hz = options.rate_hz;
  for (const Marker& m : markers) out.markers.push_back(m.name);
  for (size_t p = 0; p < truth.postures.size(); ++p) {
    const TruthPosture& posture = truth.postures[p];
    out.frames.push_back(static_cast<int64_t>(p) + 1);
    out.times.push_back(static_cast<double>(p) / options.rate_hz);
    std::vector<Eigen::Vector3d> row;
    for (const Marker& m : markers) {
      double flexion = 0;
      if (m.joint)
        for (double q : posture.coordinates[Index(*m.joint)]) flexion += q * q;
      const double amount = std::min(1.0, std::sqrt(flexion) / (M_PI / 2));
      const Eigen::Vector3d on_bone = m.at + options.skin_artefact_mm * amount * m.slide;
      Eigen::Vector3d x = posture.poses[Index(m.bone)] * on_bone;
      if (p > 0 || options.noise_mm > 0) x += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      row.push_back(x);
    }
    out.positions.push_back(std::move(row));
  }
  return out;
}

}  // namespace handkin
