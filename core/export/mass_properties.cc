#include "core/export/mass_properties.h"

namespace handkin {

std::array<std::optional<MassProperties>, kBoneCount> BoneMassProperties(const LabelVolume& labels,
                                                                         double density) {
  // Sums over voxel indices (exact in doubles for any grid the readers accept); the
  // transform to millimetres is applied once per bone.
  struct Sums {
    int64_t n = 0;
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    Eigen::Matrix3d ss = Eigen::Matrix3d::Zero();
  };
  std::array<Sums, kBoneCount> sums;
  const Grid& g = labels.grid;
  for (int64_t k = 0; k < g.dims[2]; ++k) {
    for (int64_t j = 0; j < g.dims[1]; ++j) {
      for (int64_t i = 0; i < g.dims[0]; ++i) {
        const auto bone = LabelVolume::BoneOfCode(labels.bone_codes[g.Linear(i, j, k)]);
        if (!bone) continue;
        Sums& b = sums[Index(*bone)];
        const Eigen::Vector3d v(static_cast<double>(i), static_cast<double>(j),
                                static_cast<double>(k));
        ++b.n;
        b.s += v;
        b.ss += v * v.transpose();
      }
    }
  }
  const Eigen::Matrix3d d = g.Directions();
  const double voxel_volume = g.VoxelVolume();
  // A voxel's own inertia about its centre, per unit mass.
  Eigen::Matrix3d own = Eigen::Matrix3d::Zero();
  for (int a = 0; a < 3; ++a) {
    const Eigen::Vector3d e = d.col(a);
    own += (e.squaredNorm() * Eigen::Matrix3d::Identity() - e * e.transpose()) / 12.0;
  }
  std::array<std::optional<MassProperties>, kBoneCount> out;
  for (int b = 0; b < kBoneCount; ++b) {
    const Sums& s = sums[b];
    if (s.n == 0) continue;
    MassProperties m;
    m.voxels = s.n;
    m.volume_mm3 = static_cast<double>(s.n) * voxel_volume;
    m.mass_kg = m.volume_mm3 * density;
    const Eigen::Vector3d mean = s.s / static_cast<double>(s.n);
    m.centroid_mm = g.IndexToScanner(mean);
    // Covariance of the voxel centres, in millimetres.
    const Eigen::Matrix3d cov =
        d * (s.ss / static_cast<double>(s.n) - mean * mean.transpose()) * d.transpose();
    m.inertia_kg_mm2 =
        m.mass_kg * (cov.trace() * Eigen::Matrix3d::Identity() - cov) + m.mass_kg * own;
    out[b] = m;
  }
  return out;
}

}  // namespace handkin
