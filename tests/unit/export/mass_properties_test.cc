// Mass properties of segmented bones against the closed forms of solid boxes.
#include "core/export/mass_properties.h"

#include <gtest/gtest.h>

#include "core/geometry/rotation.h"
#include "core/util/random.h"

namespace handkin {
namespace {

// A label map holding one box of bone `b`: voxels [lo, lo + size) along each axis.
LabelVolume Box(const Grid& grid, Bone b, const std::array<int64_t, 3>& lo,
                const std::array<int64_t, 3>& size) {
  LabelVolume v;
  v.grid = grid;
  v.bone_codes.assign(static_cast<size_t>(grid.VoxelCount()), 0);
  for (int64_t k = lo[2]; k < lo[2] + size[2]; ++k)
    for (int64_t j = lo[1]; j < lo[1] + size[1]; ++j)
      for (int64_t i = lo[0]; i < lo[0] + size[0]; ++i)
        v.bone_codes[grid.Linear(i, j, k)] = LabelVolume::CodeOf(b);
  return v;
}

TEST(MassProperties, ABoxOfVoxelsHasTheInertiaOfTheSolidBox) {
  const Eigen::Vector3d spacing(0.5, 0.4, 0.3);
  const Grid grid = Grid::AxisAligned({30, 20, 16}, spacing, {10, -5, 2});
  const std::array<int64_t, 3> lo = {4, 3, 2}, size = {20, 10, 8};
  const auto props = BoneMassProperties(Box(grid, Bone::kMC3, lo, size));
  ASSERT_TRUE(props[Index(Bone::kMC3)].has_value());
  EXPECT_FALSE(props[Index(Bone::kMC2)].has_value());
  const MassProperties& m = *props[Index(Bone::kMC3)];
  const Eigen::Vector3d extent(size[0] * spacing[0], size[1] * spacing[1], size[2] * spacing[2]);
  EXPECT_NEAR(m.volume_mm3, extent.prod(), 1e-9);
  EXPECT_NEAR(m.mass_kg, extent.prod() * kBoneDensityKgPerMm3, 1e-15);
  // Centre: the box's middle (voxel centres at origin + i * spacing).
  const Eigen::Vector3d centre =
      Eigen::Vector3d(10, -5, 2) + Eigen::Vector3d((lo[0] + (size[0] - 1) / 2.0) * spacing[0],
                                                   (lo[1] + (size[1] - 1) / 2.0) * spacing[1],
                                                   (lo[2] + (size[2] - 1) / 2.0) * spacing[2]);
  EXPECT_LT((m.centroid_mm - centre).norm(), 1e-9);
  const double a = extent[0], b = extent[1], c = extent[2];
  const Eigen::Vector3d expected(m.mass_kg * (b * b + c * c) / 12, m.mass_kg * (a * a + c * c) / 12,
                                 m.mass_kg * (a * a + b * b) / 12);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(m.inertia_kg_mm2(i, i), expected[i], 1e-12 * expected[i] + 1e-18) << i;
    for (int j = 0; j < 3; ++j) {
      if (i != j) {
        EXPECT_NEAR(m.inertia_kg_mm2(i, j), 0, 1e-15);
      }
    }
  }
}

TEST(MassProperties, TurningTheGridTurnsTheInertia) {
  Rng rng(3);
  const Eigen::Matrix3d r = RandomRotation(rng);
  Grid aligned = Grid::AxisAligned({24, 18, 12}, {0.5, 0.5, 0.5}, {0, 0, 0});
  Grid turned = aligned;
  turned.index_to_scanner.topLeftCorner<3, 3>() = r * aligned.Directions();
  const auto a = BoneMassProperties(Box(aligned, Bone::kPP2, {2, 2, 2}, {18, 8, 6}));
  const auto t = BoneMassProperties(Box(turned, Bone::kPP2, {2, 2, 2}, {18, 8, 6}));
  const Eigen::Matrix3d expected = r * a[Index(Bone::kPP2)]->inertia_kg_mm2 * r.transpose();
  EXPECT_LT((t[Index(Bone::kPP2)]->inertia_kg_mm2 - expected).norm(), 1e-12 * expected.norm());
  EXPECT_LT((t[Index(Bone::kPP2)]->centroid_mm - r * a[Index(Bone::kPP2)]->centroid_mm).norm(),
            1e-9);
}

}  // namespace
}  // namespace handkin
