#include "core/phantom/posture_sampler.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>

#include "core/geometry/rotation.h"
#include "core/util/random.h"

namespace handkin {
namespace {

bool ShareAJoint(Bone a, Bone b) {
  for (const auto& j : AllJoints()) {
    if ((j.parent == a && j.child == b) || (j.parent == b && j.child == a)) return true;
  }
  return false;
}

// Up to ~250 surface points of a bone, in its reference position.
std::vector<Eigen::Vector3d> SurfaceSamples(const BoneShape& s) {
  const size_t stride = std::max<size_t>(1, s.mesh.vertices.size() / 250);
  std::vector<Eigen::Vector3d> out;
  for (size_t i = 0; i < s.mesh.vertices.size(); i += stride) out.push_back(s.mesh.vertices[i]);
  return out;
}

// The smallest distance from a's surface samples to b's surface, both posed; stops early
// once below `stop`.
double PairClearance(const HandModel& m, const std::vector<Eigen::Vector3d>& samples_a, Bone a,
                     Bone b, const std::array<RigidTransform, kBoneCount>& poses, double stop) {
  const BoneShape& sa = m.bone(a);
  const BoneShape& sb = m.bone(b);
  const Eigen::Vector3d ca = poses[Index(a)] * sa.centroid;
  const Eigen::Vector3d cb = poses[Index(b)] * sb.centroid;
  const double reach_a = 0.5 * sa.length_mm + 2.0 * sa.radius_mm;
  const double reach_b = 0.5 * sb.length_mm + 2.0 * sb.radius_mm;
  if ((ca - cb).norm() > reach_a + reach_b + 5.0) return 1e9;
  const RigidTransform a_to_b = poses[Index(b)].Inverse() * poses[Index(a)];
  double best = 1e9;
  for (const auto& p : samples_a) {
    best = std::min(best, sb.sdf.Sample(a_to_b * p));
    if (best < stop) break;
  }
  return best;
}

struct Clearance {
  double mm = 1e9;
  Bone a = Bone::kMC2, b = Bone::kMC2;
};

Clearance LeastClearance(const HandModel& m,
                         const std::array<std::vector<Eigen::Vector3d>, kBoneCount>& samples,
                         const std::array<RigidTransform, kBoneCount>& poses, double stop) {
  Clearance c;
  for (int i = 0; i < kBoneCount; ++i) {
    for (int j = 0; j < kBoneCount; ++j) {
      const Bone a = static_cast<Bone>(i), b = static_cast<Bone>(j);
      if (i == j || ShareAJoint(a, b)) continue;
      const double d = PairClearance(m, samples[i], a, b, poses, stop);
      if (d < c.mm) c = {d, a, b};
      if (c.mm < stop) return c;
    }
  }
  return c;
}

// How strongly a coordinate follows the posture's shared factors.
enum Factor { kNone, kGrip, kSpread, kThumb };
Factor FactorOf(const JointInfo& j, MotionRole role) {
  if (j.finger == 1) return kThumb;
  if (role == MotionRole::kAbduction && j.kind == JointKind::kMCP) return kSpread;
  if (role == MotionRole::kFlexion) return kGrip;
  return kNone;
}

}  // namespace

bool PostureSamplerOptions::IsValid(std::string* why) const {
  if (count < 1 || count > 1000) {
    *why = fmt::format("postures = {} must lie in [1, 1000]", count);
    return false;
  }
  if (!(global_rotation_deg >= 0 && global_rotation_deg <= 30 && global_translation_mm >= 0 &&
        global_translation_mm <= 50)) {
    *why = "the whole hand's motion between scans must lie within 30 degrees and 50 mm";
    return false;
  }
  if (!(clearance_mm >= 0 && clearance_mm < 5)) {
    *why = fmt::format("clearance_mm = {} must lie in [0, 5)", clearance_mm);
    return false;
  }
  return true;
}

double MinimumClearance(const HandModel& model,
                        const std::array<RigidTransform, kBoneCount>& poses) {
  std::array<std::vector<Eigen::Vector3d>, kBoneCount> samples;
  for (int i = 0; i < kBoneCount; ++i)
    samples[i] = SurfaceSamples(model.bone(static_cast<Bone>(i)));
  return LeastClearance(model, samples, poses, -1e9).mm;
}

std::vector<Posture> SamplePostures(const HandModel& model, const PostureSamplerOptions& options,
                                    uint64_t seed) {
  const int n = options.count;
  Rng rng(MixSeed(seed, 0x9057));

  // Latent values: shared factors per posture plus an own part per coordinate.
  std::vector<std::array<double, 4>> factors(n);
  for (auto& f : factors) f = {0.0, rng.Normal(), rng.Normal(), rng.Normal()};
  constexpr double kWeight[4] = {0.0, 0.6, 0.8, 0.5};

  std::vector<JointCoordinates> q(n, model.ZeroCoordinates());
  for (const auto& info : AllJoints()) {
    const JointTruth& jt = model.joint(info.joint);
    for (size_t k = 0; k < jt.roles.size(); ++k) {
      const Factor factor = FactorOf(info, jt.roles[k]);
      const double w = kWeight[factor];
      std::vector<double> z(n);
      for (int i = 0; i < n; ++i)
        z[i] = w * factors[i][factor] + std::sqrt(1 - w * w) * rng.Normal();
      // Rank transform: stratified over the range, correlations kept, ends reached exactly.
      std::vector<int> order(n);
      std::iota(order.begin(), order.end(), 0);
      std::sort(order.begin(), order.end(), [&](int a, int b) { return z[a] < z[b]; });
      const auto [lo, hi] = jt.range[k];
      for (int r = 0; r < n; ++r) {
        double u = (r + rng.Uniform()) / n;
        if (r == 0) u = 0.0;
        if (r == n - 1) u = 1.0;
        q[order[r]][Index(info.joint)][k] = lo + (hi - lo) * u;
      }
    }
  }

  std::array<std::vector<Eigen::Vector3d>, kBoneCount> samples;
  for (int i = 0; i < kBoneCount; ++i)
    samples[i] = SurfaceSamples(model.bone(static_cast<Bone>(i)));

  // The hand's centre, about which it moves a little between scans.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& b : AllBones()) centre += model.bone(b.bone).centroid / kBoneCount;

  std::vector<Posture> out;
  out.reserve(n + 1);
  Posture ref;
  ref.name = "p00";
  ref.coordinates = model.ZeroCoordinates();
  ref.poses = model.BonePoses(ref.root, ref.coordinates);
  out.push_back(std::move(ref));

  for (int i = 0; i < n; ++i) {
    Posture p;
    p.name = fmt::format("p{:02d}", i + 1);
    const Eigen::Matrix3d r = MatrixFromRotationVector(
        RandomUnitVector(rng) * DegToRad(options.global_rotation_deg) * rng.Uniform());
    const Eigen::Vector3d t =
        RandomUnitVector(rng) * options.global_translation_mm * std::cbrt(rng.Uniform());
    p.root = {r, centre - r * centre + t};
    p.coordinates = q[i];
    for (;;) {
      p.poses = model.BonePoses(p.root, p.coordinates);
      const Clearance c = LeastClearance(model, samples, p.poses, options.clearance_mm);
      if (c.mm >= options.clearance_mm || p.relaxations >= 40) break;
      // Relax the two chains that collide toward the reference posture.
      ++p.relaxations;
      for (Bone b : {c.a, c.b}) {
        for (Joint j : ChainTo(b)) {
          for (double& v : p.coordinates[Index(j)]) v *= 0.9;
        }
      }
    }
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace handkin
