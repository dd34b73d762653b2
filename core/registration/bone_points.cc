#include "core/registration/bone_points.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <fmt/format.h>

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

  // Keep the top voxels: one per boundary voxel, within the limits.
  std::vector<uint32_t> candidates;
  candidates.reserve(count / 4);
  for (size_t p = 0; p < count; ++p) {
    if (score[p] > 0) candidates.push_back(static_cast<uint32_t>(p));
  }
  const size_t keep = std::min<size_t>(
      candidates.size(), static_cast<size_t>(std::clamp<int64_t>(boundary, options.min_points, options.max_points)));
  std::nth_element(candidates.begin(), candidates.begin() + static_cast<std::ptrdiff_t>(keep), candidates.end(),
                   [&](uint32_t a, uint32_t b) { return score[a] > score[b]; });
  candidates.resize(keep);
  std::sort(candidates.begin(), candidates.end());  // deterministic order
  out.quantile_percent = 100.0 * static_cast<double>(keep) / static_cast<double>(count);

  // Sub-voxel refinement: the parabola through the score at -1, 0, +1 along each axis.
  const std::array<int64_t, 3> step = {1, sy, sz};
  out.points.reserve(keep);
  out.normals.reserve(keep);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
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
    out.points.push_back(x);
    const Eigen::Vector3f d = dipole[p];
    out.normals.push_back(d.norm() > 0 ? d.cast<double>().normalized() : Eigen::Vector3d::UnitZ());
    sum += x;
  }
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
    const bool wanted = bones.empty() || std::find(bones.begin(), bones.end(), b.bone) != bones.end();
    if (wanted && !boxes[Index(b.bone)].empty()) todo.push_back(b.bone);
  }
  std::vector<BonePoints> out(todo.size());
  parallel.Run(static_cast<int64_t>(todo.size()), [&](int64_t i) {
    out[i] = ExtractOne(labels, image, todo[i], boxes[Index(todo[i])], options);
  });
  return out;
}

}  // namespace handkin
