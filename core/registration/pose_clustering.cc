#include "core/registration/pose_clustering.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <fmt/format.h>
#include <unordered_map>

#include "core/geometry/absolute_orientation.h"
#include "core/geometry/haar_ball.h"
#include "core/geometry/rotation.h"
#include "core/geometry/rotation_mean.h"

namespace handkin {
namespace {

// A triangle shape with its vertices ordered by their sides: |p1p2| = a (longest),
// |p2p3| = b, |p3p1| = c (shortest). The order is the correspondence.
struct Shape {
  double a = 0, b = 0, c = 0;
};

using Triple = std::array<uint32_t, 3>;

std::vector<uint8_t> RandomMask(int n, double fraction, Rng& rng) {
  std::vector<uint8_t> m(n);
  for (auto& v : m) v = rng.Bernoulli(fraction);
  return m;
}

std::optional<Shape> DrawShape(const TriplePointSet& x, const std::vector<uint8_t>& active,
                               const ClusteringOptions& o, Rng& rng) {
  const int n = x.size();
  const double lo = o.min_side_share * x.extent(), hi = o.max_side_share * x.extent();
  const double gap = 3 * o.side_tolerance_mm;
  for (int attempt = 0; attempt < 4000; ++attempt) {
    const int i = static_cast<int>(rng.UniformInt(n)), j = static_cast<int>(rng.UniformInt(n)),
              k = static_cast<int>(rng.UniformInt(n));
    if (i == j || j == k || i == k || !active[i] || !active[j] || !active[k]) continue;
    std::array<double, 3> s = {(x.point(i) - x.point(j)).norm(), (x.point(j) - x.point(k)).norm(),
                               (x.point(k) - x.point(i)).norm()};
    std::sort(s.begin(), s.end(), std::greater<>());
    if (s[2] < lo || s[0] > hi || s[0] - s[1] < gap || s[1] - s[2] < gap) continue;
    // No sliver triangles: the height over the longest side at least a quarter of it.
    const double p = 0.5 * (s[0] + s[1] + s[2]);
    const double area = std::sqrt(std::max(0.0, p * (p - s[0]) * (p - s[1]) * (p - s[2])));
    if (2 * area / s[0] < 0.25 * s[0]) continue;
    return Shape{s[0], s[1], s[2]};
  }
  return std::nullopt;
}

// The normals' directions in the triangle's frame, each component in three bins. Near a bin
// edge a Y triple is filed under both neighbours, so small normal noise does not lose it.
constexpr double kEdge = 0.38, kSlack = 0.12;

Eigen::Matrix3d TriangleFrame(const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                              const Eigen::Vector3d& p3) {
  const Eigen::Vector3d e1 = (p2 - p1).normalized();
  const Eigen::Vector3d e3 = e1.cross(p3 - p1).normalized();
  Eigen::Matrix3d f;
  f.row(0) = e1.transpose();
  f.row(1) = e3.cross(e1).transpose();
  f.row(2) = e3.transpose();
  return f;
}

int Bin(double v) { return v < -kEdge ? 0 : (v > kEdge ? 2 : 1); }

uint32_t ExactKey(const Eigen::Matrix3d& frame, const std::array<Eigen::Vector3d, 3>& normals) {
  uint32_t key = 0;
  for (const auto& n : normals) {
    const Eigen::Vector3d c = frame * n;
    for (int a = 0; a < 3; ++a) key = key * 3 + static_cast<uint32_t>(Bin(c[a]));
  }
  return key;
}

void TolerantKeys(const Eigen::Matrix3d& frame, const std::array<Eigen::Vector3d, 3>& normals,
                  std::vector<uint32_t>& keys) {
  keys.assign(1, 0);
  for (const auto& n : normals) {
    const Eigen::Vector3d c = frame * n;
    for (int a = 0; a < 3; ++a) {
      const int b = Bin(c[a]);
      int other = -1;
      if (std::abs(c[a] - kEdge) < kSlack) other = b == 1 ? 2 : 1;
      if (std::abs(c[a] + kEdge) < kSlack) other = b == 1 ? 0 : 1;
      const size_t m = keys.size();
      for (size_t i = 0; i < m; ++i) {
        if (other >= 0 && keys.size() < 64) keys.push_back(keys[i] * 3 + static_cast<uint32_t>(other));
        keys[i] = keys[i] * 3 + static_cast<uint32_t>(b);
      }
    }
  }
}

// All active Y triples of the shape, filed by normal key (sorted (key, triple) pairs).
struct CongruentTriples {
  std::vector<Triple> triples;
  std::vector<std::pair<uint32_t, uint32_t>> index;  // (key, triple), sorted

  std::span<const std::pair<uint32_t, uint32_t>> Lookup(uint32_t key) const {
    const auto lo = std::lower_bound(index.begin(), index.end(), std::make_pair(key, 0u));
    auto hi = lo;
    while (hi != index.end() && hi->first == key) ++hi;
    return {lo, hi};
  }
};

CongruentTriples FileCongruentTriples(const TriplePointSet& y, const std::vector<uint8_t>& active,
                                      const Shape& s, double tol) {
  constexpr size_t kMaxTriples = 200000;
  CongruentTriples t;
  std::vector<uint32_t> keys;
  for (int i = 0; i < y.size() && t.triples.size() < kMaxTriples; ++i) {
    if (!active[i]) continue;
    const auto shell_a = y.Shell(i, s.a, tol);
    const auto shell_c = y.Shell(i, s.c, tol);
    for (const auto& j : shell_a) {
      if (!active[j.index]) continue;
      for (const auto& k : shell_c) {
        if (!active[k.index] || k.index == j.index) continue;
        const double b = (y.point(static_cast<int>(j.index)) - y.point(static_cast<int>(k.index))).norm();
        if (std::abs(b - s.b) > tol) continue;
        const Triple tri = {static_cast<uint32_t>(i), j.index, k.index};
        const Eigen::Matrix3d frame = TriangleFrame(y.point(i), y.point(static_cast<int>(j.index)),
                                                    y.point(static_cast<int>(k.index)));
        TolerantKeys(frame, {y.normal(i), y.normal(static_cast<int>(j.index)), y.normal(static_cast<int>(k.index))}, keys);
        for (uint32_t key : keys) t.index.emplace_back(key, static_cast<uint32_t>(t.triples.size()));
        t.triples.push_back(tri);
      }
    }
  }
  std::sort(t.index.begin(), t.index.end());
  return t;
}

std::optional<Triple> DrawTriple(const TriplePointSet& x, const std::vector<uint8_t>& active,
                                 const Shape& s, double tol, Rng& rng) {
  const int i = static_cast<int>(rng.UniformInt(static_cast<uint64_t>(x.size())));
  if (!active[i]) return std::nullopt;
  const auto shell_a = x.Shell(i, s.a, tol);
  if (shell_a.empty()) return std::nullopt;
  const auto& j = shell_a[rng.UniformInt(shell_a.size())];
  if (!active[j.index]) return std::nullopt;
  std::vector<uint32_t> thirds;
  for (const auto& k : x.Shell(i, s.c, tol)) {
    if (!active[k.index] || k.index == j.index) continue;
    const double b = (x.point(static_cast<int>(j.index)) - x.point(static_cast<int>(k.index))).norm();
    if (std::abs(b - s.b) <= tol) thirds.push_back(k.index);
  }
  if (thirds.empty()) return std::nullopt;
  return Triple{static_cast<uint32_t>(i), j.index, thirds[rng.UniformInt(thirds.size())]};
}

struct Hypothesis {
  RigidTransform motion;
  Eigen::Vector3d displacement;  // of the centroid
  Eigen::Matrix<double, 6, 1> u; // clustering coordinates, in bandwidths
};

uint64_t BinKey(const Eigen::Matrix<double, 6, 1>& u) {
  uint64_t key = 0;
  for (int a = 0; a < 6; ++a) {
    const int64_t b = static_cast<int64_t>(std::floor(u[a])) + 512;
    key = (key << 10) | static_cast<uint64_t>(std::clamp<int64_t>(b, 0, 1023));
  }
  return key;
}

// Flat-kernel mean shift from `start`; returns the mode and the members within the kernel.
std::pair<Eigen::Matrix<double, 6, 1>, std::vector<int>> MeanShift(
    const std::vector<Eigen::Matrix<double, 6, 1>>& u, Eigen::Matrix<double, 6, 1> m) {
  std::vector<int> members;
  for (int it = 0; it < 30; ++it) {
    members.clear();
    Eigen::Matrix<double, 6, 1> sum = Eigen::Matrix<double, 6, 1>::Zero();
    for (size_t k = 0; k < u.size(); ++k) {
      if ((u[k] - m).squaredNorm() <= 1.0) {
        members.push_back(static_cast<int>(k));
        sum += u[k];
      }
    }
    if (members.empty()) break;
    const Eigen::Matrix<double, 6, 1> next = sum / static_cast<double>(members.size());
    const double step = (next - m).norm();
    m = next;
    if (step < 1e-3) break;
  }
  return {m, members};
}

}  // namespace

bool ClusteringOptions::IsValid(std::string* why) const {
  if (!(side_tolerance_mm > 0 && rotation_bandwidth > 0 && translation_bandwidth_mm > 0)) {
    *why = "clustering tolerances and bandwidths must be positive";
    return false;
  }
  if (!(subset_fraction > 0 && subset_fraction <= 1) || max_x_triples < 1 || stop_count < 2) {
    *why = "subset fraction must lie in (0, 1], max_x_triples >= 1, stop_count >= 2";
    return false;
  }
  if (!(min_side_share > 0 && max_side_share <= 1 && min_side_share < max_side_share)) {
    *why = "triangle side shares must satisfy 0 < min < max <= 1";
    return false;
  }
  return true;
}

std::optional<ClusteringEstimate> EstimatePoseByClustering(const TriplePointSet& x,
                                                           const TriplePointSet& y,
                                                           const Eigen::Vector3d& centroid,
                                                           const ClusteringOptions& o, Rng& rng) {
  if (x.size() < 3 || y.size() < 3) return std::nullopt;
  const std::vector<uint8_t> xa = RandomMask(x.size(), o.subset_fraction, rng);
  const std::vector<uint8_t> ya = RandomMask(y.size(), o.subset_fraction, rng);
  const double tol = o.side_tolerance_mm;

  std::optional<Shape> shape;
  CongruentTriples table;
  // A shape whose congruent triples are rare in Y (it fits poorly on this bone) is redrawn.
  for (int attempt = 0; attempt < 8; ++attempt) {
    shape = DrawShape(x, xa, o, rng);
    if (!shape) return std::nullopt;
    table = FileCongruentTriples(y, ya, *shape, tol);
    if (table.triples.size() >= 20) break;
  }
  if (table.triples.empty()) return std::nullopt;

  const double max_residual2 = 3.0 * (1.5 * tol) * (1.5 * tol);
  const double min_normal_cos = 0.5;
  std::vector<Hypothesis> hyps;
  std::vector<Eigen::Matrix<double, 6, 1>> us;
  std::unordered_map<uint64_t, int> bins;
  int best_bin = 0;
  ClusteringEstimate est;
  auto coordinates = [&](const Eigen::Matrix3d& r, const Eigen::Vector3d& d) {
    Eigen::Matrix<double, 6, 1> u;
    u.head<3>() = HaarBallFromRotation(r) / o.rotation_bandwidth;
    u.tail<3>() = d / o.translation_bandwidth_mm;
    return u;
  };

  for (est.x_triples = 0; est.x_triples < o.max_x_triples && best_bin < o.stop_count; ++est.x_triples) {
    const auto xt = DrawTriple(x, xa, *shape, tol, rng);
    if (!xt) continue;
    const std::array<Eigen::Vector3d, 3> xp = {x.point(static_cast<int>((*xt)[0])), x.point(static_cast<int>((*xt)[1])),
                                               x.point(static_cast<int>((*xt)[2]))};
    const std::array<Eigen::Vector3d, 3> xn = {x.normal(static_cast<int>((*xt)[0])), x.normal(static_cast<int>((*xt)[1])),
                                               x.normal(static_cast<int>((*xt)[2]))};
    const uint32_t key = ExactKey(TriangleFrame(xp[0], xp[1], xp[2]), xn);
    for (const auto& [k, ti] : table.Lookup(key)) {
      const Triple& yt = table.triples[ti];
      const std::array<Eigen::Vector3d, 3> yp = {y.point(static_cast<int>(yt[0])), y.point(static_cast<int>(yt[1])),
                                                 y.point(static_cast<int>(yt[2]))};
      const auto m = AlignThreePoints(xp, yp);
      if (!m) continue;
      double residual2 = 0;
      bool normals_agree = true;
      for (int v = 0; v < 3; ++v) {
        residual2 += (*m * xp[v] - yp[v]).squaredNorm();
        normals_agree &= (m->rotation * xn[v]).dot(y.normal(static_cast<int>(yt[v]))) >= min_normal_cos;
      }
      if (residual2 > max_residual2 || !normals_agree) continue;
      Hypothesis h{*m, m->CentroidDisplacement(centroid), {}};
      h.u = coordinates(h.motion.rotation, h.displacement);
      best_bin = std::max(best_bin, ++bins[BinKey(h.u)]);
      us.push_back(h.u);
      hyps.push_back(h);
    }
  }
  est.hypotheses = static_cast<int>(hyps.size());
  if (hyps.empty()) return std::nullopt;

  // Mean shift from the fullest bins; the densest mode wins.
  std::vector<std::pair<int, uint64_t>> ranked;
  for (const auto& [key, count] : bins) ranked.emplace_back(count, key);
  std::sort(ranked.begin(), ranked.end(), std::greater<>());
  std::vector<int> best_members;
  for (size_t s = 0; s < std::min<size_t>(ranked.size(), 4); ++s) {
    Eigen::Matrix<double, 6, 1> start = Eigen::Matrix<double, 6, 1>::Zero();
    int n = 0;
    for (size_t k = 0; k < us.size(); ++k) {
      if (BinKey(us[k]) == ranked[s].second) {
        start += us[k];
        ++n;
      }
    }
    auto [mode, members] = MeanShift(us, start / n);
    if (members.size() > best_members.size()) best_members = std::move(members);
  }
  if (best_members.empty()) return std::nullopt;

  // Re-centre on the mode and shift once more: near a half turn the Haar ball's antipodes are
  // one rotation, and near the identity its scale is uniform.
  std::vector<Eigen::Matrix3d> rs;
  for (int k : best_members) rs.push_back(hyps[k].motion.rotation);
  const Eigen::Matrix3d pivot = ChordalMeanRotation(rs);
  Eigen::Vector3d pivot_d = Eigen::Vector3d::Zero();
  for (int k : best_members) pivot_d += hyps[k].displacement / static_cast<double>(best_members.size());
  std::vector<Eigen::Matrix<double, 6, 1>> local(hyps.size());
  for (size_t k = 0; k < hyps.size(); ++k) local[k] = coordinates(pivot.transpose() * hyps[k].motion.rotation, hyps[k].displacement - pivot_d);
  const auto [mode, members] = MeanShift(local, Eigen::Matrix<double, 6, 1>::Zero());
  if (members.empty()) return std::nullopt;

  rs.clear();
  Eigen::Vector3d d = Eigen::Vector3d::Zero();
  for (int k : members) {
    rs.push_back(hyps[k].motion.rotation);
    d += hyps[k].displacement;
  }
  d /= static_cast<double>(members.size());
  est.motion = RigidTransform::FromCentroidDisplacement(MeanRotation(rs).rotation, d, centroid);
  est.support = static_cast<int>(members.size());
  return est;
}

}  // namespace handkin
