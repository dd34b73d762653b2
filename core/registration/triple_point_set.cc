#include "core/registration/triple_point_set.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <numeric>

#include "core/util/random.h"

namespace handkin {

TriplePointSet TriplePointSet::Build(const BonePoints& points, int subsample, uint64_t seed) {
  TriplePointSet s;
  const int n_all = static_cast<int>(points.points.size());
  std::vector<int> order(n_all);
  std::iota(order.begin(), order.end(), 0);
  Rng rng(seed);
  const int n = std::min(n_all, subsample);
  for (int i = 0; i < n; ++i) {  // partial Fisher-Yates
    std::swap(order[i],
              order[i + static_cast<int>(rng.UniformInt(static_cast<uint64_t>(n_all - i)))]);
  }
  s.points_.reserve(n);
  s.normals_.reserve(n);
  for (int i = 0; i < n; ++i) {
    s.points_.push_back(points.points[order[i]]);
    s.normals_.push_back(points.normals[order[i]]);
    for (int a = 0; a < 3; ++a) s.xyz_.push_back(static_cast<float>(points.points[order[i]][a]));
  }
  if (n > 0) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& p : s.points_) mean += p / n;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& p : s.points_) cov += (p - mean) * (p - mean).transpose() / n;
    const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues();
    s.sigma_ = Eigen::Vector3d(ev[2], ev[1], ev[0]).cwiseMax(0.0).cwiseSqrt();
  }
  s.neighbours_.resize(static_cast<size_t>(n) * (n > 0 ? n - 1 : 0));
  std::vector<Neighbour> unsorted(static_cast<size_t>(n > 0 ? n - 1 : 0));
  std::vector<uint32_t> counts;
  for (int i = 0; i < n; ++i) {
    int k = 0;
    float far = 0;
    for (int j = 0; j < n; ++j) {
      if (j == i) continue;
      const float d = static_cast<float>((s.points_[i] - s.points_[j]).norm());
      unsorted[k++] = {d, static_cast<uint32_t>(j)};
      far = std::max(far, d);
    }
    s.extent_ = std::max(s.extent_, static_cast<double>(far));
    // A counting sort by distance in 0.05 mm bins: linear time, and within a bin the order
    // does not matter to shells a tolerance wide.
    constexpr float kBin = 0.05f;
    const size_t bins = static_cast<size_t>(far / kBin) + 2;
    counts.assign(bins + 1, 0);
    for (const Neighbour& nb : unsorted) ++counts[static_cast<size_t>(nb.distance / kBin) + 1];
    for (size_t b = 0; b < bins; ++b) counts[b + 1] += counts[b];
    Neighbour* row = s.neighbours_.data() + static_cast<size_t>(i) * (n - 1);
    for (const Neighbour& nb : unsorted)
      row[counts[static_cast<size_t>(nb.distance / kBin)]++] = nb;
  }
  return s;
}

std::span<const TriplePointSet::Neighbour> TriplePointSet::Shell(int i, double d,
                                                                 double tol) const {
  const int n = size();
  if (n < 2) return {};
  const Neighbour* row = neighbours_.data() + static_cast<size_t>(i) * (n - 1);
  const Neighbour* end = row + (n - 1);
  const auto lo = std::lower_bound(row, end, static_cast<float>(d - tol),
                                   [](const Neighbour& a, float v) { return a.distance < v; });
  const auto hi = std::upper_bound(lo, end, static_cast<float>(d + tol),
                                   [](float v, const Neighbour& a) { return v < a.distance; });
  return {lo, hi};
}

}  // namespace handkin
