#include "core/registration/icp.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <nanoflann.hpp>

#include "core/geometry/rotation.h"

namespace handkin {

struct IcpTarget::Index {
  struct Cloud {
    std::vector<Eigen::Vector3d> points;
    size_t kdtree_get_point_count() const { return points.size(); }
    double kdtree_get_pt(size_t i, size_t dim) const { return points[i][static_cast<int>(dim)]; }
    template <class B>
    bool kdtree_get_bbox(B&) const {
      return false;
    }
  };
  using Tree =
      nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud, 3>;

  Cloud cloud;
  std::unique_ptr<Tree> tree;
  int neighbours = 12;
  std::vector<Eigen::Vector3d> normals;  // filled on demand
  std::vector<uint8_t> has_normal;

  const Eigen::Vector3d& NormalOf(uint32_t i);
};

namespace {

// A nanoflann result set for the one nearest point closer than a bound: the tree prunes every
// branch beyond the bound from the first node on. ICP seeds it with the pairing limit and with
// last iteration's partner (the motion moved a little since), which makes the search a few
// node visits; the answer is the exact nearest point within the bound.
class NearestWithin {
 public:
  explicit NearestWithin(double bound2) : best_(bound2) {}
  void Seed(double d2, uint32_t index) {
    if (d2 < best_) {
      best_ = d2;
      index_ = index;
      found_ = true;
    }
  }
  size_t size() const { return found_ ? 1 : 0; }
  bool full() const { return true; }  // prune by worstDist() from the start
  bool addPoint(double d2, uint32_t index) {
    Seed(d2, index);
    return true;
  }
  double worstDist() const { return best_; }
  bool found() const { return found_; }
  uint32_t index() const { return index_; }
  double distance2() const { return best_; }

 private:
  double best_;
  uint32_t index_ = 0;
  bool found_ = false;
};

constexpr uint32_t kNoPartner = 0xFFFFFFFFu;

}  // namespace

IcpTarget::IcpTarget(std::span<const Eigen::Vector3d> points, int normal_neighbours)
    : index_(std::make_unique<Index>()) {
  index_->cloud.points.assign(points.begin(), points.end());
  index_->tree = std::make_unique<Index::Tree>(3, index_->cloud,
                                               nanoflann::KDTreeSingleIndexAdaptorParams(10));
  index_->tree->buildIndex();
  index_->neighbours = std::max(3, normal_neighbours);
  index_->normals.resize(points.size());
  index_->has_normal.assign(points.size(), 0);
}

const Eigen::Vector3d& IcpTarget::Index::NormalOf(uint32_t i) {
  if (has_normal[i]) return normals[i];
  // PCA over the nearest neighbours, computed when a pair first needs it: ICP touches a
  // fraction of a large bone's points.
  const size_t k = std::min<size_t>(static_cast<size_t>(neighbours), cloud.points.size());
  uint32_t idx[64];
  double d2[64];
  const size_t found = tree->knnSearch(cloud.points[i].data(), std::min<size_t>(k, 64), idx, d2);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (size_t j = 0; j < found; ++j) mean += cloud.points[idx[j]];
  mean /= static_cast<double>(std::max<size_t>(found, 1));
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (size_t j = 0; j < found; ++j) {
    cov += (cloud.points[idx[j]] - mean) * (cloud.points[idx[j]] - mean).transpose();
  }
  normals[i] = Eigen::Vector3d::UnitZ();
  // The closed-form 3x3 solver: a surface neighbourhood has one small eigenvalue well apart
  // from the others, where it is as exact as the iterative solver and several times faster.
  if (found >= 3) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(cov);
    normals[i] = eig.eigenvectors().col(0);
  }
  has_normal[i] = 1;
  return normals[i];
}

IcpTarget::~IcpTarget() = default;
IcpTarget::IcpTarget(IcpTarget&&) noexcept = default;
IcpTarget& IcpTarget::operator=(IcpTarget&&) noexcept = default;

bool IcpOptions::IsValid(std::string* why) const {
  if (max_iterations < 1 || !(keep_fraction > 0.1 && keep_fraction <= 1) ||
      !(max_pair_distance_mm > 0) || !(start_factor >= 1) || max_source_points < 10 ||
      normal_neighbours < 3 ||
      !(robust_width == 0 || (robust_width >= 1 && std::isfinite(robust_width)))) {
    *why =
        "ICP needs iterations >= 1, keep fraction in (0.1, 1], a positive pair distance, "
        "a start factor >= 1, >= 10 source points, >= 3 normal neighbours and a robust width "
        "of 0 (off) or a finite width >= 1";
    return false;
  }
  return true;
}

IcpResult IcpTarget::Refine(std::span<const Eigen::Vector3d> source, const RigidTransform& initial,
                            const IcpOptions& o) const {
  IcpResult result;
  result.motion = initial;
  const size_t stride =
      std::max<size_t>(1, source.size() / static_cast<size_t>(o.max_source_points));
  std::vector<Eigen::Vector3d> src;
  for (size_t i = 0; i < source.size(); i += stride) src.push_back(source[i]);

  struct Pair {
    Eigen::Vector3d p, n;
    double r;  // signed point-to-plane distance
  };
  std::vector<Pair> pairs;
  pairs.reserve(src.size());
  std::vector<uint32_t> partner(src.size(), kNoPartner);  // each source point's last nearest
  // Pairs within max_distance, trimmed to the keep_fraction closest along the normals.
  auto pair_up = [&](const RigidTransform& motion, double max_distance) {
    pairs.clear();
    const double max_d2 = max_distance * max_distance;
    for (size_t s = 0; s < src.size(); ++s) {
      const Eigen::Vector3d p = motion * src[s];
      // The nearest point within max_distance; none, and the point has no pair.
      NearestWithin nearest(max_d2 * (1 + 1e-12));
      if (partner[s] != kNoPartner)
        nearest.Seed((p - index_->cloud.points[partner[s]]).squaredNorm(), partner[s]);
      index_->tree->findNeighbors(nearest, p.data(), nanoflann::SearchParams());
      if (!nearest.found() || nearest.distance2() > max_d2) continue;
      const uint32_t j = nearest.index();
      partner[s] = j;
      const Eigen::Vector3d& n = index_->NormalOf(j);
      pairs.push_back({p, n, (p - index_->cloud.points[j]).dot(n)});
    }
    if (pairs.size() < 6) return false;
    const size_t keep = std::max<size_t>(6, static_cast<size_t>(o.keep_fraction * pairs.size()));
    std::nth_element(pairs.begin(), pairs.begin() + static_cast<std::ptrdiff_t>(keep - 1),
                     pairs.end(),
                     [](const Pair& a, const Pair& b) { return std::abs(a.r) < std::abs(b.r); });
    pairs.resize(keep);
    return true;
  };
  auto rms = [&] {
    double sum = 0;
    for (const Pair& q : pairs) sum += q.r * q.r;
    return std::sqrt(sum / static_cast<double>(pairs.size()));
  };
  if (pair_up(initial, o.max_pair_distance_mm)) result.initial_rms_mm = rms();
  double limit = o.start_factor * o.max_pair_distance_mm;
  std::vector<double> abs_r;  // the robust scale's workspace, reused by every iteration
  for (result.iterations = 0; result.iterations < o.max_iterations; ++result.iterations) {
    const bool final_limit = limit <= o.max_pair_distance_mm;
    if (!pair_up(result.motion, limit)) break;
    limit = std::max(o.max_pair_distance_mm, 0.7 * limit);
    // Minimise sum ((w x (p - c) + t) . n + r)^2 over the small rotation w about the pairs'
    // centre c and the translation t (centred for conditioning).
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const Pair& q : pairs) c += q.p / static_cast<double>(pairs.size());
    Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    double sum_r2 = 0;
    // The robust scale from the kept pairs (the trimmed ones are the far tail already), floored
    // at a micrometre so that a fit that is all but exact weighs its pairs, not rounding noise.
    // Where fewer than six pairs would keep any weight the problem is too thin to weigh: the
    // pairs then count alike.
    double width = 0;
    if (o.robust_width > 0) {
      abs_r.resize(pairs.size());
      for (size_t k = 0; k < pairs.size(); ++k) abs_r[k] = std::abs(pairs[k].r);
      std::nth_element(abs_r.begin(), abs_r.begin() + static_cast<std::ptrdiff_t>(abs_r.size() / 2),
                       abs_r.end());
      width = std::max(1e-3, o.robust_width * 1.4826 * abs_r[abs_r.size() / 2]);
      const auto inside =
          std::count_if(abs_r.begin(), abs_r.end(), [&](double r) { return r < width; });
      if (inside < 6) width = 0;
    }
    for (const Pair& q : pairs) {
      Eigen::Matrix<double, 6, 1> j;
      j.head<3>() = (q.p - c).cross(q.n);
      j.tail<3>() = q.n;
      double w = 1.0;
      if (width > 0) {
        const double u = q.r / width;
        w = std::abs(u) < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
      }
      a += w * j * j.transpose();
      b -= w * j * q.r;
      sum_r2 += q.r * q.r;
    }
    result.rms_mm = std::sqrt(sum_r2 / static_cast<double>(pairs.size()));
    result.pairs = static_cast<int>(pairs.size());
    const Eigen::Matrix<double, 6, 1> step = a.ldlt().solve(b);
    if (!step.allFinite()) break;
    const Eigen::Matrix3d dr = MatrixFromRotationVector(step.head<3>());
    const RigidTransform delta{dr, c - dr * c + step.tail<3>()};
    result.motion = delta * result.motion;
    // Converged once a step is below 1e-5 rad (0.0006 deg) and 0.1 um: a tenth of the
    // tolerance cost a fifth of the iterations and changed no pose by 0.001 deg.
    if (final_limit && step.head<3>().norm() < 1e-5 && step.tail<3>().norm() < 1e-4) {
      result.converged = true;
      ++result.iterations;
      break;
    }
  }
  if (pair_up(result.motion, o.max_pair_distance_mm)) {
    result.rms_mm = rms();
    result.pairs = static_cast<int>(pairs.size());
  }
  return result;
}

}  // namespace handkin
