#include "core/registration/bone_points.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <optional>

#include "core/volume/interpolation.h"

namespace handkin {
namespace {

struct Box {
  std::array<int64_t, 3> lo{INT64_MAX, INT64_MAX, INT64_MAX};
  std::array<int64_t, 3> hi{INT64_MIN, INT64_MIN, INT64_MIN};
  bool empty() const { return lo[0] > hi[0]; }
};

// The voxel bounding box of every bone, in one pass over the label map.
std::array<Box, kBoneCount> BoneBoxes(const LabelVolume& labels) {
  std::array<Box, kBoneCount> boxes;
  const auto& d = labels.grid.dims;
  size_t p = 0;
  for (int64_t k = 0; k < d[2]; ++k) {
    for (int64_t j = 0; j < d[1]; ++j) {
      for (int64_t i = 0; i < d[0]; ++i, ++p) {
        const uint8_t c = labels.bone_codes[p];
        if (c == 0) continue;
        Box& b = boxes[c - 1];
        const int64_t ijk[3] = {i, j, k};
        for (int a = 0; a < 3; ++a) {
          b.lo[a] = std::min(b.lo[a], ijk[a]);
          b.hi[a] = std::max(b.hi[a], ijk[a]);
        }
      }
    }
  }
  return boxes;
}

// Where the image itself has its edge near a point: along the dipole's direction within
// `reach` mm, the steepest rise locates the edge, and the point goes to where the intensity
// crosses a level (first half the bright level inside the edge, then half that of the edges
// around it) - robust to blur, where the steepest point of a ramp is not, and blind to how dark
// the thin cortex outside happens to look, which depends on the partial volume with whatever
// lies beyond it. The mask only guides where to look, so a segmenter's boundary offsets do not
// move the point: the paper's "double strategy" and its use of the interpolated image to refine
// the points. The profile is sampled once and kept for the second level.
class EdgeProfile {
 public:
  // nullopt where there is no marked edge within reach, or the profile does not cross half
  // its bright level near it.
  static std::optional<EdgeProfile> Find(const GreyVolume& image, const Eigen::Matrix3d& to_index,
                                         const Eigen::Vector3d& x, const Eigen::Vector3d& normal,
                                         double reach, double min_contrast) {
    EdgeProfile e;
    e.x_ = x;
    e.normal_ = normal;
    const int n = static_cast<int>(std::round(reach / kStep));
    e.m_ = n + kSide + 1;
    e.v_.resize(static_cast<size_t>(2 * e.m_ + 1));
    const Eigen::Vector3d origin_index = image.grid.ScannerToIndex(x);
    const Eigen::Vector3d step_index = to_index * (normal * kStep);
    for (int s = -e.m_; s <= e.m_; ++s)
      e.v_[static_cast<size_t>(s + e.m_)] = SampleCubic(image, origin_index + s * step_index);
    double best = 0;
    for (int s = -n; s <= n; ++s) {
      const double g = e.at(s + 1) - e.at(s - 1);  // positive: brighter along the normal
      if (g > best) {
        best = g;
        e.edge_ = s;
      }
    }
    if (best <= 0 || e.edge_ == -n || e.edge_ == n) return std::nullopt;  // none in the window
    double lo = e.at(e.edge_);
    e.bright_ = e.at(e.edge_);
    for (int s = e.edge_ - kSide; s <= e.edge_; ++s) lo = std::min(lo, e.at(s));
    for (int s = e.edge_; s <= e.edge_ + kSide; ++s) e.bright_ = std::max(e.bright_, e.at(s));
    // A weak "edge" is noise or texture: where the mask boundary has no image edge behind it
    // (a slab the segmenter left out, a cut through marrow), the point is dropped.
    if (e.bright_ - lo < min_contrast * e.bright_) return std::nullopt;
    const auto own = e.Crossing(0.5 * e.bright_);
    if (!own) return std::nullopt;
    e.position_ = *own;
    return e;
  }

  double bright() const { return bright_; }  // the bright level the edge rises to
  const Eigen::Vector3d& position() const { return position_; }  // at half of bright()

  // Where the profile crosses `level`, nearest its steepest point.
  std::optional<Eigen::Vector3d> Crossing(double level) const {
    for (int d = 0; d <= kSide; ++d) {
      for (int s : {edge_ + d, edge_ - d - 1}) {
        if (s < -m_ || s + 1 > m_) continue;
        const double a = at(s), b = at(s + 1);
        if (a <= level && b > level) return x_ + (s + (level - a) / (b - a)) * kStep * normal_;
      }
    }
    return std::nullopt;
  }

 private:
  static constexpr double kStep = 0.1;
  static constexpr int kSide = 8;  // levels are taken within 0.8 mm on either side of the edge
  double at(int s) const { return v_[static_cast<size_t>(s + m_)]; }

  Eigen::Vector3d x_, normal_, position_;
  std::vector<double> v_;
  int m_ = 0, edge_ = 0;
  double bright_ = 0;
};

// The mean bright level of the edges around each point (within a few millimetres). Edges whose
// bright side is much darker than that lie in a banding stripe, whose own edges distort the
// profile: they are dropped. Comparing with the neighbourhood, not the whole bone, keeps the
// thin parts of small bones, whose marrow is dimmed by partial volume.
std::vector<double> NeighbourhoodMeans(const std::vector<Eigen::Vector3d>& points,
                                       const std::vector<double>& bright) {
  constexpr double kCell = 3.0;
  struct Cell {
    double sum = 0;
    int count = 0;
  };
  auto key = [&](const Eigen::Vector3d& x) {
    const Eigen::Vector3d c = (x / kCell).array().floor();
    return std::array<int64_t, 3>{static_cast<int64_t>(c.x()), static_cast<int64_t>(c.y()),
                                  static_cast<int64_t>(c.z())};
  };
  std::map<std::array<int64_t, 3>, Cell> cells;
  for (size_t q = 0; q < points.size(); ++q) {
    Cell& c = cells[key(points[q])];
    c.sum += bright[q];
    ++c.count;
  }
  std::vector<double> means(points.size());
  for (size_t q = 0; q < points.size(); ++q) {
    const auto k = key(points[q]);
    double sum = 0;
    int count = 0;
    for (int64_t dz = -1; dz <= 1; ++dz) {
      for (int64_t dy = -1; dy <= 1; ++dy) {
        for (int64_t dx = -1; dx <= 1; ++dx) {
          const auto it = cells.find({k[0] + dx, k[1] + dy, k[2] + dz});
          if (it == cells.end()) continue;
          sum += it->second.sum;
          count += it->second.count;
        }
      }
    }
    means[q] = sum / count;
  }
  return means;
}

BonePoints ExtractOne(const LabelVolume& labels, const GreyVolume* image, Bone bone, const Box& box,
                      const PointExtractionOptions& options) {
  BonePoints out;
  out.bone = bone;
  // The padded box: two voxels beyond the mask so the boundary's outer side is scored too.
  constexpr int kPad = 2;
  std::array<int64_t, 3> origin, n;
  for (int a = 0; a < 3; ++a) {
    origin[a] = box.lo[a] - kPad;
    n[a] = box.hi[a] - box.lo[a] + 1 + 2 * kPad;
  }
  const int64_t sy = n[0], sz = n[0] * n[1];
  const size_t count = static_cast<size_t>(sz * n[2]);
  std::vector<float> density(count, 0.0f);
  std::vector<uint8_t> mask(count, 0);
  const uint8_t code = LabelVolume::CodeOf(bone);
  for (int64_t k = 0; k < n[2]; ++k) {
    for (int64_t j = 0; j < n[1]; ++j) {
      for (int64_t i = 0; i < n[0]; ++i) {
        const int64_t gi = origin[0] + i, gj = origin[1] + j, gk = origin[2] + k;
        if (!labels.grid.Contains(gi, gj, gk)) continue;
        const int64_t g = labels.grid.Linear(gi, gj, gk);
        if (labels.bone_codes[g] != code) continue;
        const size_t p = static_cast<size_t>(i + sy * j + sz * k);
        mask[p] = 1;
        density[p] = image ? image->values[g] : 1.0f;
      }
    }
  }

  // The eight corner offsets in millimetres.
  const Eigen::Matrix3d dirs = labels.grid.Directions();
  std::array<Eigen::Vector3f, 8> offset_mm;
  std::array<int64_t, 8> offset_index;
  for (int c = 0; c < 8; ++c) {
    const int di = (c & 1) ? 1 : -1, dj = (c & 2) ? 1 : -1, dk = (c & 4) ? 1 : -1;
    offset_mm[c] = (dirs * Eigen::Vector3d(di, dj, dk)).cast<float>();
    offset_index[c] = di + sy * dj + sz * dk;
  }
  std::vector<float> score(count, 0.0f);
  std::vector<Eigen::Vector3f> dipole(count, Eigen::Vector3f::Zero());
  int64_t boundary = 0;
  for (int64_t k = 1; k + 1 < n[2]; ++k) {
    for (int64_t j = 1; j + 1 < n[1]; ++j) {
      for (int64_t i = 1; i + 1 < n[0]; ++i) {
        const size_t p = static_cast<size_t>(i + sy * j + sz * k);
        const float centre = density[p];
        Eigen::Vector3f v = Eigen::Vector3f::Zero();
        for (int c = 0; c < 8; ++c) v += (density[p + offset_index[c]] - centre) * offset_mm[c];
        score[p] = v.norm();
        dipole[p] = v;
        if (mask[p] && (!mask[p - 1] || !mask[p + 1] || !mask[p - sy] || !mask[p + sy] ||
                        !mask[p - sz] || !mask[p + sz])) {
          ++boundary;
        }
        out.mask_voxels += mask[p];
      }
    }
  }

  // Candidates lie in a band of two voxels on either side of the mask's boundary: the edge the
  // segmenter drew, or the image's own edge next to it. Stripes and texture deep inside the
  // bone cannot take the places of a dim part of its boundary.
  std::vector<uint8_t> band(count, 0);
  for (int64_t k = 1; k + 1 < n[2]; ++k) {
    for (int64_t j = 1; j + 1 < n[1]; ++j) {
      for (int64_t i = 1; i + 1 < n[0]; ++i) {
        const size_t p = static_cast<size_t>(i + sy * j + sz * k);
        const bool edge = mask[p] != mask[p - 1] || mask[p] != mask[p + 1] ||
                          mask[p] != mask[p - sy] || mask[p] != mask[p + sy] ||
                          mask[p] != mask[p - sz] || mask[p] != mask[p + sz];
        if (!edge) continue;
        for (int64_t dz = -1; dz <= 1; ++dz) {
          for (int64_t dy = -1; dy <= 1; ++dy) {
            for (int64_t dx = -1; dx <= 1; ++dx)
              band[static_cast<size_t>(static_cast<int64_t>(p) + dx + sy * dy + sz * dz)] = 1;
          }
        }
      }
    }
  }
  // Keep the top voxels: two per boundary voxel of the mask (the edge has an inner and an outer
  // side), within the limits, so the whole boundary is covered however bright its parts are.
  std::vector<uint32_t> candidates;
  candidates.reserve(count / 4);
  for (size_t p = 0; p < count; ++p) {
    if (band[p] && score[p] > 0) candidates.push_back(static_cast<uint32_t>(p));
  }
  const size_t keep = std::min<size_t>(
      candidates.size(), static_cast<size_t>(std::clamp<int64_t>(2 * boundary, options.min_points,
                                                                 options.max_points)));
  std::nth_element(candidates.begin(), candidates.begin() + static_cast<std::ptrdiff_t>(keep),
                   candidates.end(), [&](uint32_t a, uint32_t b) { return score[a] > score[b]; });
  candidates.resize(keep);
  std::sort(candidates.begin(), candidates.end());  // deterministic order
  out.quantile_percent = 100.0 * static_cast<double>(keep) / static_cast<double>(count);

  const Eigen::Matrix3d to_index = labels.grid.Directions().inverse();
  // On a grid coarser than the image's edge needs, one voxel's share of the boundary is
  // sampled at several places: the image carries sub-voxel edge information that one point
  // per voxel would waste (a distal phalanx has ~150 voxels at 0.76 mm). The count stays
  // within max_points.
  const double lateral = labels.grid.Spacing().maxCoeff();
  int per_axis = 1;
  if (image && options.edge_sample_spacing_mm > 0) {
    per_axis =
        std::clamp(static_cast<int>(std::ceil(lateral / options.edge_sample_spacing_mm)), 1, 4);
    while (per_axis > 1 && static_cast<int64_t>(keep) * per_axis * per_axis > options.max_points)
      --per_axis;
  }
  // Sub-voxel refinement: the parabola through the score at -1, 0, +1 along each axis.
  const std::array<int64_t, 3> step = {1, sy, sz};
  out.points.reserve(keep);
  out.normals.reserve(keep);
  std::vector<EdgeProfile> edges;  // one per point, with an image
  for (uint32_t p : candidates) {
    const int64_t i = p % sy, j = (p / sy) % n[1], k = p / sz;
    Eigen::Vector3d ijk(static_cast<double>(origin[0] + i), static_cast<double>(origin[1] + j),
                        static_cast<double>(origin[2] + k));
    const int64_t idx[3] = {i, j, k};
    for (int a = 0; a < 3; ++a) {
      if (idx[a] < 2 || idx[a] + 2 >= n[a]) continue;
      const double s0 = score[p - step[a]], s1 = score[p], s2 = score[p + step[a]];
      const double curvature = s0 - 2 * s1 + s2;
      if (curvature < 0) ijk[a] += std::clamp(0.5 * (s0 - s2) / curvature, -0.5, 0.5);
    }
    const Eigen::Vector3d x = labels.grid.IndexToScanner(ijk);
    const Eigen::Vector3f d = dipole[p];
    const Eigen::Vector3d normal =
        d.norm() > 0 ? d.cast<double>().normalized() : Eigen::Vector3d::UnitZ();
    if (!image || options.image_edge_reach_mm <= 0) {
      out.points.push_back(x);
      out.normals.push_back(normal);
      continue;
    }
    // The image edge is looked for along the normal from `per_axis` x `per_axis` places
    // spread over the voxel's share of the boundary.
    const Eigen::Vector3d t1 = normal.unitOrthogonal(), t2 = normal.cross(t1);
    for (int a = 0; a < per_axis; ++a) {
      for (int b = 0; b < per_axis; ++b) {
        const Eigen::Vector3d start =
            x + lateral * (((a + 0.5) / per_axis - 0.5) * t1 + ((b + 0.5) / per_axis - 0.5) * t2);
        auto edge = EdgeProfile::Find(*image, to_index, start, normal, options.image_edge_reach_mm,
                                      options.min_edge_contrast);
        if (!edge) continue;
        out.points.push_back(edge->position());
        out.normals.push_back(normal);
        edges.push_back(std::move(*edge));
      }
    }
  }
  if (!edges.empty()) {
    // Banded edges go; the others move to where the image crosses half of the bright level
    // around them rather than half of their own: an iso-surface of the blurred image, which
    // moves with the bone, where a profile's own maximum depends on the direction it was
    // taken in - on the voxel grid, which lies differently in every scan.
    std::vector<double> bright(edges.size());
    for (size_t q = 0; q < edges.size(); ++q) bright[q] = edges[q].bright();
    const std::vector<double> means = NeighbourhoodMeans(out.points, bright);
    size_t kept = 0;
    for (size_t q = 0; q < out.points.size(); ++q) {
      if (bright[q] < options.min_bright_share * means[q]) continue;
      out.points[kept] = edges[q].Crossing(0.5 * means[q]).value_or(out.points[q]);
      out.normals[kept] = out.normals[q];
      ++kept;
    }
    out.points.resize(kept);
    out.normals.resize(kept);
  }
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& x : out.points) sum += x;
  if (!out.points.empty()) out.centroid = sum / static_cast<double>(out.points.size());
  return out;
}

}  // namespace

bool PointExtractionOptions::IsValid(std::string* why) const {
  if (min_points < 10 || max_points < min_points || max_points > 1000000) {
    *why = fmt::format("point limits [{}, {}] must satisfy 10 <= min <= max <= 1e6", min_points,
                       max_points);
    return false;
  }
  return true;
}

StatusOr<std::vector<BonePoints>> ExtractBonePoints(const LabelVolume& labels,
                                                    const GreyVolume* image,
                                                    std::span<const Bone> bones,
                                                    const PointExtractionOptions& options,
                                                    ParallelFor& parallel) {
  std::string why;
  if (!options.IsValid(&why)) return InvalidArgumentError("points-options-invalid", why);
  if (image) HANDKIN_RETURN_IF_ERROR(CheckSameGrid(labels.grid, image->grid));
  const auto boxes = BoneBoxes(labels);
  std::vector<Bone> todo;
  for (const auto& b : AllBones()) {
    const bool wanted =
        bones.empty() || std::find(bones.begin(), bones.end(), b.bone) != bones.end();
    if (wanted && !boxes[Index(b.bone)].empty()) todo.push_back(b.bone);
  }
  std::vector<BonePoints> out(todo.size());
  parallel.Run(static_cast<int64_t>(todo.size()), [&](int64_t i) {
    out[i] = ExtractOne(labels, image, todo[i], boxes[Index(todo[i])], options);
  });
  return out;
}

StatusOr<std::vector<BonePoints>> ReadBonePoints(const std::string& labels_path,
                                                 const std::string& image_path,
                                                 const LabelReadOptions& read,
                                                 std::span<const Bone> bones,
                                                 ParallelFor& parallel) {
  HANDKIN_ASSIGN_OR_RETURN(const LabelVolume labels, ReadLabelVolume(labels_path, read));
  std::optional<GreyVolume> image;
  if (!image_path.empty()) {
    HANDKIN_ASSIGN_OR_RETURN(image, ReadGreyVolume(image_path, read.limits));
    HANDKIN_RETURN_IF_ERROR(CheckSameGrid(labels.grid, image->grid).WithContext(image_path));
  }
  return ExtractBonePoints(labels, image ? &*image : nullptr, bones, {}, parallel);
}

}  // namespace handkin
