#include "core/registration/label_propagation.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace handkin {
namespace {

// The share of bone `code` at continuous voxel coordinates `u` of `labels` (trilinear, 0
// outside the grid).
double MaskValue(const LabelVolume& labels, uint8_t code, const Eigen::Vector3d& u) {
  const auto& d = labels.grid.dims;
  const double fx = std::floor(u.x()), fy = std::floor(u.y()), fz = std::floor(u.z());
  const int64_t i0 = static_cast<int64_t>(fx), j0 = static_cast<int64_t>(fy),
                k0 = static_cast<int64_t>(fz);
  const double tx = u.x() - fx, ty = u.y() - fy, tz = u.z() - fz;
  double sum = 0;
  for (int c = 0; c < 8; ++c) {
    const int64_t i = i0 + (c & 1), j = j0 + ((c >> 1) & 1), k = k0 + ((c >> 2) & 1);
    if (i < 0 || j < 0 || k < 0 || i >= d[0] || j >= d[1] || k >= d[2]) continue;
    if (labels.bone_codes[static_cast<size_t>(labels.grid.Linear(i, j, k))] != code) continue;
    sum +=
        ((c & 1) ? tx : 1 - tx) * (((c >> 1) & 1) ? ty : 1 - ty) * (((c >> 2) & 1) ? tz : 1 - tz);
  }
  return sum;
}

struct Claim {
  int64_t voxel;
  float value;
};

// The voxels of `grid` that bone `bone` carried by `motion` reaches, with how deep.
std::vector<Claim> ClaimsOf(const LabelVolume& reference, Bone bone, const VoxelBox& box,
                            const RigidTransform& motion, const Grid& grid) {
  // The reference box's corners carried into the target grid bound the voxels to visit.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner((c & 1) ? box.hi[0] + 1.0 : box.lo[0] - 1.0,
                                 (c & 2) ? box.hi[1] + 1.0 : box.lo[1] - 1.0,
                                 (c & 4) ? box.hi[2] + 1.0 : box.lo[2] - 1.0);
    const Eigen::Vector3d u = grid.ScannerToIndex(motion * reference.grid.IndexToScanner(corner));
    lo = lo.cwiseMin(u);
    hi = hi.cwiseMax(u);
  }
  std::array<int64_t, 3> a, b;
  for (int k = 0; k < 3; ++k) {
    a[k] = std::max<int64_t>(0, static_cast<int64_t>(std::floor(lo[k])));
    b[k] = std::min<int64_t>(grid.dims[k] - 1, static_cast<int64_t>(std::ceil(hi[k])));
  }
  // Target index -> reference index, as one affine map.
  const Eigen::Matrix4d to_reference = reference.grid.index_to_scanner.inverse() *
                                       motion.Inverse().ToMatrix() * grid.index_to_scanner;
  const Eigen::Matrix3d m = to_reference.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = to_reference.topRightCorner<3, 1>();
  const uint8_t code = LabelVolume::CodeOf(bone);
  std::vector<Claim> claims;
  for (int64_t k = a[2]; k <= b[2]; ++k) {
    for (int64_t j = a[1]; j <= b[1]; ++j) {
      for (int64_t i = a[0]; i <= b[0]; ++i) {
        const Eigen::Vector3d u = m * Eigen::Vector3d(i, j, k) + t;
        const double v = MaskValue(reference, code, u);
        if (v >= 0.5) claims.push_back({grid.Linear(i, j, k), static_cast<float>(v)});
      }
    }
  }
  return claims;
}

}  // namespace

LabelVolume PropagateLabels(const LabelVolume& reference, const BoneMotions& motions,
                            const Grid& grid, ParallelFor& parallel) {
  const auto boxes = reference.BoneBoxes();
  std::vector<Bone> bones;
  for (const auto& info : AllBones()) {
    if (motions[Index(info.bone)] && !boxes[Index(info.bone)].empty()) bones.push_back(info.bone);
  }
  std::vector<std::vector<Claim>> claims(bones.size());
  parallel.Run(static_cast<int64_t>(bones.size()), [&](int64_t n) {
    const Bone b = bones[static_cast<size_t>(n)];
    claims[static_cast<size_t>(n)] =
        ClaimsOf(reference, b, boxes[Index(b)], *motions[Index(b)], grid);
  });
  LabelVolume out;
  out.grid = grid;
  out.mapping = reference.mapping;
  out.bone_codes.assign(static_cast<size_t>(grid.VoxelCount()), 0);
  std::vector<float> depth(out.bone_codes.size(), 0.0f);
  for (size_t n = 0; n < bones.size(); ++n) {
    const uint8_t code = LabelVolume::CodeOf(bones[n]);
    for (const Claim& c : claims[n]) {
      const size_t v = static_cast<size_t>(c.voxel);
      if (c.value <= depth[v]) continue;
      depth[v] = c.value;
      out.bone_codes[v] = code;
    }
  }
  for (uint8_t c : out.bone_codes) {
    if (c) ++out.voxel_counts[c - 1];
  }
  return out;
}

std::array<std::optional<double>, kBoneCount> DiceByBone(const LabelVolume& a,
                                                         const LabelVolume& b) {
  std::array<int64_t, kBoneCount> both{}, na{}, nb{};
  const size_t n = std::min(a.bone_codes.size(), b.bone_codes.size());
  for (size_t v = 0; v < n; ++v) {
    const uint8_t ca = a.bone_codes[v], cb = b.bone_codes[v];
    if (ca) ++na[ca - 1];
    if (cb) ++nb[cb - 1];
    if (ca && ca == cb) ++both[ca - 1];
  }
  std::array<std::optional<double>, kBoneCount> dice;
  for (int i = 0; i < kBoneCount; ++i) {
    if (na[i] + nb[i] > 0) dice[i] = 2.0 * both[i] / static_cast<double>(na[i] + nb[i]);
  }
  return dice;
}

}  // namespace handkin
