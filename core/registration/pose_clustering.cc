#include "core/registration/pose_clustering.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <tuple>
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
    // No slivers: the height over the longest side must span a good part of the bone's width,
    // or the rotation about the longest side is poorly determined.
    const double p = 0.5 * (s[0] + s[1] + s[2]);
    const double area = std::sqrt(std::max(0.0, p * (p - s[0]) * (p - s[1]) * (p - s[2])));
    if (2 * area / s[0] < 1.5 * x.principal_sigma()[1]) continue;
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

// 0 below -kEdge, 2 above kEdge, else 1; without branches, which the normals' components
// would mispredict a third of the time in the tables' inner loop.
int Bin(double v) {
  return static_cast<int>(v >= -kEdge) + static_cast<int>(v > kEdge);
}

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
      const uint32_t b = static_cast<uint32_t>(Bin(c[a]));
      int other = -1;
      if (std::abs(c[a] - kEdge) < kSlack) other = b == 1 ? 2 : 1;
      if (std::abs(c[a] + kEdge) < kSlack) other = b == 1 ? 0 : 1;
      const size_t m = keys.size();
      if (other < 0 || m >= 64) {
        for (size_t i = 0; i < m; ++i) keys[i] = keys[i] * 3 + b;
        continue;
      }
      // Every key so far splits in two: this bin and its neighbour.
      keys.resize(std::min<size_t>(64, 2 * m));
      for (size_t i = 0; i < m; ++i) {
        if (m + i < keys.size()) keys[m + i] = keys[i] * 3 + static_cast<uint32_t>(other);
        keys[i] = keys[i] * 3 + b;
      }
    }
  }
}

constexpr uint32_t kKeyCount = 19683;  // 27 bins for each of three normals

// Active Y triples of the shape, filed by normal key (a counting sort: keys are small).
struct CongruentTriples {
  std::vector<Triple> triples;
  std::vector<uint32_t> offsets;  // kKeyCount + 1
  std::vector<uint32_t> filed;    // triple indices grouped by key

  std::span<const uint32_t> Lookup(uint32_t key) const {
    return {filed.data() + offsets[key], filed.data() + offsets[key + 1]};
  }
};

CongruentTriples FileCongruentTriples(const TriplePointSet& y, const std::vector<uint8_t>& active,
                                      const Shape& s, double tol, size_t max_triples, Rng& rng) {
  CongruentTriples t;
  std::vector<uint32_t> keys;
  std::vector<std::pair<uint32_t, uint32_t>> pairs;  // (key, triple)
  // First vertices in random order, so a capped table is a fair sample of the bone.
  std::vector<int> first;
  for (int i = 0; i < y.size(); ++i) {
    if (active[i]) first.push_back(i);
  }
  for (size_t f = 0; f < first.size(); ++f) {
    std::swap(first[f], first[f + rng.UniformInt(first.size() - f)]);
  }
  // The inner loop compares squared distances of float copies: it runs a million times.
  const float b_lo2 = static_cast<float>(std::max(0.0, s.b - tol) * std::max(0.0, s.b - tol));
  const float b_hi2 = static_cast<float>((s.b + tol) * (s.b + tol));
  std::vector<uint32_t> js, ks;
  for (int i : first) {
    if (t.triples.size() >= max_triples) break;
    js.clear();
    ks.clear();
    for (const auto& j : y.Shell(i, s.a, tol)) {
      if (active[j.index]) js.push_back(j.index);
    }
    if (js.empty()) continue;
    for (const auto& k : y.Shell(i, s.c, tol)) {
      if (active[k.index]) ks.push_back(k.index);
    }
    for (uint32_t j : js) {
      const float* pj = y.xyz(static_cast<int>(j));
      for (uint32_t k : ks) {
        const float* pk = y.xyz(static_cast<int>(k));
        const float dx = pj[0] - pk[0], dy = pj[1] - pk[1], dz = pj[2] - pk[2];
        const float b2 = dx * dx + dy * dy + dz * dz;
        if (b2 < b_lo2 || b2 > b_hi2 || j == k) continue;
        const Triple tri = {static_cast<uint32_t>(i), j, k};
        const Eigen::Matrix3d frame =
            TriangleFrame(y.point(i), y.point(static_cast<int>(j)), y.point(static_cast<int>(k)));
        TolerantKeys(frame,
                     {y.normal(i), y.normal(static_cast<int>(j)), y.normal(static_cast<int>(k))},
                     keys);
        for (uint32_t key : keys) pairs.emplace_back(key, static_cast<uint32_t>(t.triples.size()));
        t.triples.push_back(tri);
      }
    }
  }
  t.offsets.assign(kKeyCount + 1, 0);
  for (const auto& [key, tri] : pairs) ++t.offsets[key + 1];
  for (uint32_t k = 0; k < kKeyCount; ++k) t.offsets[k + 1] += t.offsets[k];
  t.filed.resize(pairs.size());
  std::vector<uint32_t> next(t.offsets.begin(), t.offsets.end() - 1);
  for (const auto& [key, tri] : pairs) t.filed[next[key]++] = tri;
  return t;
}

// `thirds` is the caller's scratch, reused across the few hundred draws of an estimate.
std::optional<Triple> DrawTriple(const TriplePointSet& x, const std::vector<uint8_t>& active,
                                 const Shape& s, double tol, Rng& rng,
                                 std::vector<uint32_t>& thirds) {
  const int i = static_cast<int>(rng.UniformInt(static_cast<uint64_t>(x.size())));
  if (!active[i]) return std::nullopt;
  const auto shell_a = x.Shell(i, s.a, tol);
  if (shell_a.empty()) return std::nullopt;
  const auto& j = shell_a[rng.UniformInt(shell_a.size())];
  if (!active[j.index]) return std::nullopt;
  thirds.clear();
  // |b - s.b| <= tol, compared squared (no square root per candidate).
  const double b_lo = std::max(0.0, s.b - tol), b_hi = s.b + tol;
  const double b_lo2 = b_lo * b_lo, b_hi2 = b_hi * b_hi;
  const Eigen::Vector3d& pj = x.point(static_cast<int>(j.index));
  for (const auto& k : x.Shell(i, s.c, tol)) {
    if (!active[k.index] || k.index == j.index) continue;
    const double b2 = (pj - x.point(static_cast<int>(k.index))).squaredNorm();
    if (b2 >= b_lo2 && b2 <= b_hi2) thirds.push_back(k.index);
  }
  if (thirds.empty()) return std::nullopt;
  return Triple{static_cast<uint32_t>(i), j.index, thirds[rng.UniformInt(thirds.size())]};
}

struct Hypothesis {
  RigidTransform motion;
  Eigen::Vector3d displacement;   // of the centroid
  Eigen::Matrix<double, 6, 1> u;  // clustering coordinates, in bandwidths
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
// `drift`, if given, receives the farthest the mode went from the start.
std::pair<Eigen::Matrix<double, 6, 1>, std::vector<int>> MeanShift(
    const std::vector<Eigen::Matrix<double, 6, 1>>& u, Eigen::Matrix<double, 6, 1> m,
    double* drift = nullptr) {
  std::vector<int> members;
  const Eigen::Matrix<double, 6, 1> start = m;
  if (drift) *drift = 0;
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
    if (drift) *drift = std::max(*drift, (m - start).norm());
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

struct CongruentTripleTables::Impl {
  std::vector<Shape> shapes;
  std::vector<CongruentTriples> tables;
};

CongruentTripleTables::CongruentTripleTables() : impl_(std::make_unique<Impl>()) {}
CongruentTripleTables::~CongruentTripleTables() = default;
CongruentTripleTables::CongruentTripleTables(CongruentTripleTables&&) noexcept = default;
CongruentTripleTables& CongruentTripleTables::operator=(CongruentTripleTables&&) noexcept = default;
int CongruentTripleTables::shapes() const {
  return static_cast<int>(impl_->shapes.size());
}

CongruentTripleTables CongruentTripleTables::Build(const TriplePointSet& x, const TriplePointSet& y,
                                                   const ClusteringOptions& o, Rng& rng) {
  CongruentTripleTables t;
  const std::vector<uint8_t> all_x(static_cast<size_t>(x.size()), 1);
  const std::vector<uint8_t> all_y(static_cast<size_t>(y.size()), 1);
  // A shape that hardly occurs in Y (it fits this bone poorly) is redrawn.
  for (int attempt = 0; attempt < 4 * o.table_shapes && t.shapes() < o.table_shapes; ++attempt) {
    const auto shape = DrawShape(x, all_x, o, rng);
    if (!shape) break;
    CongruentTriples table = FileCongruentTriples(y, all_y, *shape, o.side_tolerance_mm,
                                                  static_cast<size_t>(o.max_table_triples), rng);
    if (table.triples.size() < 20) continue;
    t.impl_->shapes.push_back(*shape);
    t.impl_->tables.push_back(std::move(table));
  }
  return t;
}

std::optional<ClusteringEstimate> EstimatePoseByClustering(const TriplePointSet& x,
                                                           const TriplePointSet& y,
                                                           const CongruentTripleTables& pool,
                                                           const PointDistanceGrid& y_distance,
                                                           const Eigen::Vector3d& centroid,
                                                           const ClusteringOptions& o, Rng& rng) {
  if (x.size() < 3 || y.size() < 3 || pool.shapes() == 0) return std::nullopt;
  const std::vector<uint8_t> xa = RandomMask(x.size(), o.subset_fraction, rng);
  const std::vector<uint8_t> ya = RandomMask(y.size(), o.subset_fraction, rng);
  const double tol = o.side_tolerance_mm;

  // This estimate's few shapes, drawn from the bone pair's tables.
  std::vector<int> order(static_cast<size_t>(pool.shapes()));
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  const size_t used = std::min(order.size(), static_cast<size_t>(o.shapes));
  for (size_t i = 0; i < used; ++i)
    std::swap(order[i], order[i + rng.UniformInt(order.size() - i)]);
  std::vector<const Shape*> shapes;
  std::vector<const CongruentTriples*> tables;
  for (size_t i = 0; i < used; ++i) {
    shapes.push_back(&pool.impl().shapes[static_cast<size_t>(order[i])]);
    tables.push_back(&pool.impl().tables[static_cast<size_t>(order[i])]);
  }

  const double max_residual2 = 3.0 * (1.5 * tol) * (1.5 * tol);
  const double min_normal_cos = 0.5;
  // Sized for a typical estimate's few hundred hypotheses, so that they are not regrown.
  const size_t expected = static_cast<size_t>(o.max_x_triples);
  std::vector<Hypothesis> hyps;
  std::vector<Eigen::Matrix<double, 6, 1>> us;
  std::unordered_map<uint64_t, int> bins;
  std::vector<uint64_t> keys;  // each hypothesis's bin
  hyps.reserve(expected);
  us.reserve(expected);
  keys.reserve(expected);
  bins.reserve(expected);
  int best_bin = 0;
  ClusteringEstimate est;
  auto coordinates = [&](const Eigen::Matrix3d& r, const Eigen::Vector3d& d) {
    Eigen::Matrix<double, 6, 1> u;
    u.head<3>() = HaarBallFromRotation(r) / o.rotation_bandwidth;
    u.tail<3>() = d / o.translation_bandwidth_mm;
    return u;
  };

  std::vector<uint32_t> matches, thirds;
  for (est.x_triples = 0; est.x_triples < o.max_x_triples && best_bin < o.stop_count;
       ++est.x_triples) {
    const size_t s = static_cast<size_t>(est.x_triples) % shapes.size();
    const auto xt = DrawTriple(x, xa, *shapes[s], tol, rng, thirds);
    if (!xt) continue;
    std::array<Eigen::Vector3d, 3> xp, xn;
    for (int v = 0; v < 3; ++v) {
      xp[v] = x.point(static_cast<int>((*xt)[v]));
      xn[v] = x.normal(static_cast<int>((*xt)[v]));
    }
    matches.clear();
    for (uint32_t ti : tables[s]->Lookup(ExactKey(TriangleFrame(xp[0], xp[1], xp[2]), xn))) {
      const Triple& yt = tables[s]->triples[ti];
      if (ya[yt[0]] && ya[yt[1]] && ya[yt[2]]) matches.push_back(ti);  // this estimate's subset
    }
    // Many congruent triples for one X triple: try a random few.
    for (size_t m = 0; m < matches.size() && m < static_cast<size_t>(o.max_matches_per_lookup);
         ++m) {
      std::swap(matches[m], matches[m + rng.UniformInt(matches.size() - m)]);
    }
    matches.resize(std::min(matches.size(), static_cast<size_t>(o.max_matches_per_lookup)));
    for (uint32_t ti : matches) {
      const Triple& yt = tables[s]->triples[ti];
      std::array<Eigen::Vector3d, 3> yp;
      for (int v = 0; v < 3; ++v) yp[v] = y.point(static_cast<int>(yt[v]));
      const auto m = AlignThreePoints(xp, yp);
      if (!m) continue;
      double residual2 = 0;
      bool normals_agree = true;
      for (int v = 0; v < 3; ++v) {
        residual2 += (*m * xp[v] - yp[v]).squaredNorm();
        normals_agree &=
            (m->rotation * xn[v]).dot(y.normal(static_cast<int>(yt[v]))) >= min_normal_cos;
      }
      if (residual2 > max_residual2 || !normals_agree) continue;
      Hypothesis h{*m, m->CentroidDisplacement(centroid), {}};
      h.u = coordinates(h.motion.rotation, h.displacement);
      keys.push_back(BinKey(h.u));
      best_bin = std::max(best_bin, ++bins[keys.back()]);
      us.push_back(h.u);
      hyps.push_back(h);
    }
  }
  est.hypotheses = static_cast<int>(hyps.size());
  if (hyps.empty()) return std::nullopt;

  // Density maxima by mean shift from the fullest bins.
  std::vector<std::pair<int, uint64_t>> ranked;
  for (const auto& [key, count] : bins) ranked.emplace_back(count, key);
  // Only the fullest 2 x modes start a shift; (count, key) pairs are distinct, so their
  // order is the full sort's.
  const size_t starts = std::min(ranked.size(), static_cast<size_t>(2 * o.modes));
  std::partial_sort(ranked.begin(), ranked.begin() + static_cast<std::ptrdiff_t>(starts),
                    ranked.end(), std::greater<>());
  struct Mode {
    Eigen::Matrix<double, 6, 1> u;
    std::vector<int> members;
    double fit = 0;
  };
  std::vector<Mode> modes;
  for (size_t r = 0; r < starts; ++r) {
    Eigen::Matrix<double, 6, 1> start = Eigen::Matrix<double, 6, 1>::Zero();
    int n = 0;
    for (size_t k = 0; k < us.size(); ++k) {
      const auto& u = us[k];
      if (keys[k] == ranked[r].second) {
        start += u;
        ++n;
      }
    }
    auto [u, members] = MeanShift(us, start / n);
    if (members.empty()) continue;
    const bool seen = std::any_of(modes.begin(), modes.end(),
                                  [&](const Mode& m) { return (m.u - u).norm() < 1.0; });
    if (!seen) modes.push_back({u, std::move(members), 0.0});
  }
  if (modes.empty()) return std::nullopt;
  std::sort(modes.begin(), modes.end(),
            [](const Mode& a, const Mode& b) { return a.members.size() > b.members.size(); });
  if (modes.size() > static_cast<size_t>(o.modes)) modes.resize(static_cast<size_t>(o.modes));

  // Weigh the maxima that come close to the largest by how well they lay X onto Y.
  auto mean_motion = [&](const std::vector<int>& members) {
    std::vector<Eigen::Matrix3d> rs;
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    for (int k : members) {
      rs.push_back(hyps[k].motion.rotation);
      d += hyps[k].displacement / static_cast<double>(members.size());
    }
    return RigidTransform::FromCentroidDisplacement(ChordalMeanRotation(rs), d, centroid);
  };
  auto fit_of = [&](const RigidTransform& m) {
    int on = 0;
    for (int i = 0; i < x.size(); ++i)
      on += y_distance.Distance(m * x.point(i)) <= o.fit_tolerance_mm;
    return static_cast<double>(on) / x.size();
  };
  size_t chosen = 0, close = 0;  // close: the maxima that come close to the largest
  while (close < modes.size() && modes[close].members.size() * 4 >= modes[0].members.size())
    ++close;
  for (size_t k = 0; close > 1 && k < close; ++k) {  // a lone maximum needs no weighing
    modes[k].fit = fit_of(mean_motion(modes[k].members));
    if (modes[k].fit > modes[chosen].fit) chosen = k;
  }

  // Re-centre on the chosen maximum and shift once more: near a half turn the Haar ball's
  // antipodes are one rotation, and near the identity its scale is even.
  const RigidTransform pivot = mean_motion(modes[chosen].members);
  const Eigen::Vector3d pivot_d = pivot.CentroidDisplacement(centroid);
  // Only hypotheses within kReach bandwidths of the pivot can join a kernel whose centre
  // stays within kReach - 1 of it; the others (the other maxima's and the scattered ones) are
  // sent far away without their Haar-ball coordinates, the costliest step per hypothesis.
  // Should the mode drift farther, the shift is redone over all of them: the result is exact.
  constexpr double kReach = 2.5;
  const double max_rotation_deg = [&] {
    const double rho = kReach * o.rotation_bandwidth;
    return rho >= 1 ? 180.0 : RadToDeg(RotationAngle(RotationFromHaarBall({rho, 0, 0})));
  }();
  // Beyond a half turn no rotation is excluded (a trace rounded below -1 must not be).
  const double min_trace = max_rotation_deg + 0.1 >= 180.0
                               ? -std::numeric_limits<double>::infinity()
                               : 1 + 2 * std::cos(DegToRad(max_rotation_deg + 0.1));
  const double max_d2 = std::pow(kReach * o.translation_bandwidth_mm, 2);
  auto local_of = [&](size_t k, bool all) -> Eigen::Matrix<double, 6, 1> {
    const Eigen::Vector3d dd = hyps[k].displacement - pivot_d;
    if (!all && (dd.squaredNorm() > max_d2 ||
                 (pivot.rotation.array() * hyps[k].motion.rotation.array()).sum() < min_trace)) {
      return Eigen::Matrix<double, 6, 1>::Constant(1e6);
    }
    return coordinates(pivot.rotation.transpose() * hyps[k].motion.rotation, dd);
  };
  std::vector<Eigen::Matrix<double, 6, 1>> local(hyps.size());
  for (size_t k = 0; k < hyps.size(); ++k) local[k] = local_of(k, false);
  double drift = 0;
  auto [mode, members] = MeanShift(local, Eigen::Matrix<double, 6, 1>::Zero(), &drift);
  if (drift > kReach - 1) {
    for (size_t k = 0; k < hyps.size(); ++k) local[k] = local_of(k, true);
    std::tie(mode, members) = MeanShift(local, Eigen::Matrix<double, 6, 1>::Zero());
  }
  if (members.empty()) return std::nullopt;
  std::vector<Eigen::Matrix3d> rs;
  Eigen::Vector3d d = Eigen::Vector3d::Zero();
  for (int k : members) {
    rs.push_back(hyps[k].motion.rotation);
    d += hyps[k].displacement / static_cast<double>(members.size());
  }
  est.motion = RigidTransform::FromCentroidDisplacement(MeanRotation(rs).rotation, d, centroid);
  est.support = static_cast<int>(members.size());
  est.fit = modes[chosen].fit;
  return est;
}

}  // namespace handkin
