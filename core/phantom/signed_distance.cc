#include "core/phantom/signed_distance.h"

#include <limits>

namespace handkin {
namespace {

// Inside test by winding numbers along rays parallel to axis `a`: every voxel centre gets +1
// in votes[] if the mesh winds around it along that axis.
void VoteAlongAxis(const TriangleMesh& mesh, const Eigen::Vector3d& origin, double h,
                   const std::array<int, 3>& n, int a, std::vector<uint8_t>& votes) {
  const int u = (a + 1) % 3, v = (a + 2) % 3;  // (u, v, a) is right-handed
  struct Hit {
    int64_t column;
    double t;
    int sign;
  };
  std::vector<Hit> hits;
  // An irrational offset keeps rays off vertices and shared edges, where a crossing could be
  // counted twice or not at all.
  const double du = 0.1234567 * 1e-3 * h, dv = 0.2345678 * 1e-3 * h;
  for (const auto& tri : mesh.triangles) {
    const Eigen::Vector3d& p0 = mesh.vertices[tri[0]];
    const Eigen::Vector3d& p1 = mesh.vertices[tri[1]];
    const Eigen::Vector3d& p2 = mesh.vertices[tri[2]];
    const double area = (p1[u] - p0[u]) * (p2[v] - p0[v]) - (p1[v] - p0[v]) * (p2[u] - p0[u]);
    if (std::abs(area) < 1e-18) continue;
    const double umin = std::min({p0[u], p1[u], p2[u]}), umax = std::max({p0[u], p1[u], p2[u]});
    const double vmin = std::min({p0[v], p1[v], p2[v]}), vmax = std::max({p0[v], p1[v], p2[v]});
    const int i0 = std::max(0, static_cast<int>(std::ceil((umin - origin[u] - du) / h)));
    const int i1 = std::min(n[u] - 1, static_cast<int>(std::floor((umax - origin[u] - du) / h)));
    const int j0 = std::max(0, static_cast<int>(std::ceil((vmin - origin[v] - dv) / h)));
    const int j1 = std::min(n[v] - 1, static_cast<int>(std::floor((vmax - origin[v] - dv) / h)));
    for (int j = j0; j <= j1; ++j) {
      const double cv = origin[v] + j * h + dv;
      for (int i = i0; i <= i1; ++i) {
        const double cu = origin[u] + i * h + du;
        const double w0 = ((p1[u] - cu) * (p2[v] - cv) - (p1[v] - cv) * (p2[u] - cu)) / area;
        const double w1 = ((p2[u] - cu) * (p0[v] - cv) - (p2[v] - cv) * (p0[u] - cu)) / area;
        const double w2 = 1.0 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        hits.push_back({static_cast<int64_t>(i) + static_cast<int64_t>(n[u]) * j,
                        w0 * p0[a] + w1 * p1[a] + w2 * p2[a], area > 0 ? 1 : -1});
      }
    }
  }
  std::sort(hits.begin(), hits.end(), [](const Hit& x, const Hit& y) {
    return x.column != y.column ? x.column < y.column : x.t < y.t;
  });
  std::array<int64_t, 3> stride = {1, n[0], static_cast<int64_t>(n[0]) * n[1]};
  for (size_t s = 0; s < hits.size();) {
    size_t e = s;
    while (e < hits.size() && hits[e].column == hits[s].column) ++e;
    const int i = static_cast<int>(hits[s].column % n[u]);
    const int j = static_cast<int>(hits[s].column / n[u]);
    int winding = 0;
    size_t next = s;
    for (int k = 0; k < n[a]; ++k) {
      const double t = origin[a] + k * h;
      // A triangle facing +a (positive area) is where the ray leaves the solid.
      while (next < e && hits[next].t < t) winding -= hits[next++].sign;
      if (winding > 0) votes[i * stride[u] + j * stride[v] + k * stride[a]]++;
    }
    s = e;
  }
}

// 1-D squared Euclidean distance transform (Felzenszwalb & Huttenlocher 2012): out[q] =
// min_p (q - p)^2 + f[p]. Non-features carry a huge finite f, which the lower envelope of
// parabolas handles without special cases.
void DistanceTransform1D(const std::vector<double>& f, std::vector<double>& out,
                         std::vector<int>& vtx, std::vector<double>& z) {
  const int n = static_cast<int>(f.size());
  const double inf = std::numeric_limits<double>::infinity();
  int k = 0;
  vtx[0] = 0;
  z[0] = -inf;
  z[1] = inf;
  for (int q = 1; q < n; ++q) {
    double s;
    for (;;) {  // z[0] = -inf ends the loop at k = 0 at the latest
      const int p = vtx[k];
      s = ((f[q] + static_cast<double>(q) * q) - (f[p] + static_cast<double>(p) * p)) /
          (2.0 * (q - p));
      if (s > z[k]) break;
      --k;
    }
    ++k;
    vtx[k] = q;
    z[k] = s;
    z[k + 1] = inf;
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[k + 1] < q) ++k;
    const int p = vtx[k];
    out[q] = static_cast<double>(q - p) * (q - p) + f[p];
  }
}

// Squared distance (in voxels) from every voxel to the nearest voxel where feature is true.
std::vector<double> SquaredDistanceTo(const std::vector<uint8_t>& feature,
                                      const std::array<int, 3>& n) {
  constexpr double kFar = 1e20;
  std::vector<double> d(feature.size());
  for (size_t i = 0; i < d.size(); ++i) d[i] = feature[i] ? 0.0 : kFar;
  const std::array<int64_t, 3> stride = {1, n[0], static_cast<int64_t>(n[0]) * n[1]};
  for (int a = 0; a < 3; ++a) {
    const int u = (a + 1) % 3, v = (a + 2) % 3;
    std::vector<double> f(n[a]), out(n[a]), z(n[a] + 1);
    std::vector<int> vtx(n[a]);
    for (int j = 0; j < n[v]; ++j) {
      for (int i = 0; i < n[u]; ++i) {
        const int64_t base = i * stride[u] + j * stride[v];
        for (int k = 0; k < n[a]; ++k) f[k] = d[base + k * stride[a]];
        DistanceTransform1D(f, out, vtx, z);
        for (int k = 0; k < n[a]; ++k) d[base + k * stride[a]] = out[k];
      }
    }
  }
  return d;
}

}  // namespace

SignedDistanceField SignedDistanceField::FromMesh(const TriangleMesh& mesh, double spacing,
                                                  double margin) {
  SignedDistanceField f;
  f.spacing_ = spacing;
  f.inv_spacing_ = 1.0 / spacing;
  f.margin_ = margin;
  const Eigen::Vector3d lo = mesh.BoundsMin().array() - margin;
  const Eigen::Vector3d hi = mesh.BoundsMax().array() + margin;
  f.origin_ = lo;
  for (int a = 0; a < 3; ++a) f.n_[a] = static_cast<int>(std::ceil((hi[a] - lo[a]) / spacing)) + 1;
  const size_t count = static_cast<size_t>(f.n_[0]) * f.n_[1] * f.n_[2];

  std::vector<uint8_t> votes(count, 0);
  for (int a = 0; a < 3; ++a) VoteAlongAxis(mesh, f.origin_, spacing, f.n_, a, votes);
  std::vector<uint8_t> inside(count), outside(count);
  for (size_t i = 0; i < count; ++i) {
    inside[i] = votes[i] >= 2;
    outside[i] = !inside[i];
  }
  const std::vector<double> to_inside = SquaredDistanceTo(inside, f.n_);
  const std::vector<double> to_outside = SquaredDistanceTo(outside, f.n_);
  std::vector<float> raw(count);
  for (size_t i = 0; i < count; ++i) {
    // Half a voxel puts the zero level between the last inside and first outside centres.
    raw[i] = static_cast<float>(
        inside[i] ? -(std::sqrt(to_outside[i]) - 0.5) * spacing
                  : (std::sqrt(std::min(to_inside[i], 1e12)) - 0.5) * spacing);
  }
  // One separable [1 2 1]/4 pass takes the voxel staircase out of the level sets.
  const std::array<int64_t, 3> stride = {1, f.n_[0], static_cast<int64_t>(f.n_[0]) * f.n_[1]};
  for (int a = 0; a < 3; ++a) {
    std::vector<float> next = raw;
    for (int k = 0; k < f.n_[2]; ++k) {
      for (int j = 0; j < f.n_[1]; ++j) {
        for (int i = 0; i < f.n_[0]; ++i) {
          const int idx[3] = {i, j, k};
          if (idx[a] == 0 || idx[a] == f.n_[a] - 1) continue;
          const int64_t p = i + stride[1] * j + stride[2] * k;
          next[p] = 0.25f * raw[p - stride[a]] + 0.5f * raw[p] + 0.25f * raw[p + stride[a]];
        }
      }
    }
    raw.swap(next);
  }
  f.d_ = std::move(raw);
  return f;
}

double SignedDistanceField::InsideVolume() const {
  int64_t n = 0;
  for (float v : d_) n += v < 0;
  return static_cast<double>(n) * spacing_ * spacing_ * spacing_;
}

double SignedDistanceField::OutsideValue(const Eigen::Vector3d& u) const {
  // Distance to the grid box plus the margin the grid already spans: never inside.
  const Eigen::Vector3d hi(n_[0] - 1, n_[1] - 1, n_[2] - 1);
  const Eigen::Vector3d below = (-u).cwiseMax(0.0);
  const Eigen::Vector3d above = (u - hi).cwiseMax(0.0);
  return margin_ + spacing_ * (below + above).norm();
}

}  // namespace handkin
