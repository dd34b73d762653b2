// Dipolarity points: on the mask's boundary without an image, on the image's own edge with
// one, however the segmenter drew the mask.
#include "core/registration/bone_points.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/util/thread_pool.h"

namespace handkin {
namespace {

// A ball of radius `r` mm centred in a grid of spacing h, labelled as PP3, optionally with an
// image whose bright interior ends at radius `edge` with a smooth (erf) rim.
struct Ball {
  LabelVolume labels;
  GreyVolume image;
  Eigen::Vector3d centre;
};

Ball MakeBall(double h, double mask_radius, double edge_radius) {
  Ball b;
  const int64_t n = static_cast<int64_t>(std::ceil(2 * (edge_radius + 4) / h));
  Grid g = Grid::AxisAligned({n, n, n}, Eigen::Vector3d::Constant(h), Eigen::Vector3d(10, -20, 30));
  b.centre = g.IndexToScanner(Eigen::Vector3d::Constant((n - 1) / 2.0 + 0.17));
  b.labels.grid = b.image.grid = g;
  b.labels.bone_codes.assign(static_cast<size_t>(g.VoxelCount()), 0);
  b.image.values.assign(static_cast<size_t>(g.VoxelCount()), 0.0f);
  for (int64_t k = 0; k < n; ++k) {
    for (int64_t j = 0; j < n; ++j) {
      for (int64_t i = 0; i < n; ++i) {
        const double d = (g.IndexToScanner(Eigen::Vector3d(i, j, k)) - b.centre).norm();
        const size_t v = static_cast<size_t>(g.Linear(i, j, k));
        if (d < mask_radius) b.labels.bone_codes[v] = LabelVolume::CodeOf(Bone::kPP3);
        // Marrow 1000 inside the edge, cortex 50 just outside, blurred with sigma 0.3 mm.
        b.image.values[v] = static_cast<float>(
            50 + 950 * 0.5 * std::erfc((d - edge_radius) / (std::sqrt(2.0) * 0.3)));
      }
    }
  }
  return b;
}

double RadiusError(const BonePoints& p, const Eigen::Vector3d& centre, double radius,
                   double* mean_signed) {
  double worst = 0, sum = 0;
  for (const auto& x : p.points) {
    const double e = (x - centre).norm() - radius;
    worst = std::max(worst, std::abs(e));
    sum += e;
  }
  *mean_signed = sum / static_cast<double>(p.points.size());
  return worst;
}

TEST(BonePoints, WithoutAnImageTheyLieOnTheMasksBoundary) {
  const Ball b = MakeBall(0.4, 6.0, 6.0);
  PointExtractionOptions o;
  auto points = ExtractBonePoints(b.labels, nullptr, {}, o, Serial());
  ASSERT_TRUE(points.ok());
  ASSERT_EQ(points->size(), 1u);
  const BonePoints& p = (*points)[0];
  EXPECT_EQ(p.bone, Bone::kPP3);
  EXPECT_GE(p.points.size(), 2000u);
  EXPECT_LE(p.points.size(), 20000u);
  double mean;
  EXPECT_LT(RadiusError(p, b.centre, 6.0, &mean), 0.6);  // within a voxel and a half
  EXPECT_LT(std::abs(mean), 0.2);
  EXPECT_LT((p.centroid - b.centre).norm(), 0.05);
  for (size_t i = 0; i < p.points.size(); ++i) {
    // Dipoles point to the brighter side: into the bone.
    EXPECT_GT(p.normals[i].dot(b.centre - p.points[i]), 0.0);
  }
}

TEST(BonePoints, WithAnImageTheyFollowTheImagesEdgeNotTheMask) {
  // The segmenter drew the mask 0.4 mm inside the marrow's true edge at 6 mm.
  const Ball b = MakeBall(0.4, 5.6, 6.0);
  auto with_image = ExtractBonePoints(b.labels, &b.image, {}, {}, Serial());
  auto mask_only = ExtractBonePoints(b.labels, nullptr, {}, {}, Serial());
  ASSERT_TRUE(with_image.ok() && mask_only.ok());
  double image_mean, mask_mean;
  RadiusError((*with_image)[0], b.centre, 6.0, &image_mean);
  RadiusError((*mask_only)[0], b.centre, 6.0, &mask_mean);
  EXPECT_LT(mask_mean, -0.3);            // the mask is where it was drawn
  EXPECT_LT(std::abs(image_mean), 0.1);  // the image knows better
}

TEST(BonePoints, PointCountsFollowTheBonesSize) {
  const Ball small = MakeBall(0.4, 3.0, 3.0);
  const Ball large = MakeBall(0.4, 12.0, 12.0);
  PointExtractionOptions o;
  const auto s = ExtractBonePoints(small.labels, nullptr, {}, o, Serial());
  const auto l = ExtractBonePoints(large.labels, nullptr, {}, o, Serial());
  EXPECT_EQ((*s)[0].points.size(), 2000u);  // the minimum
  EXPECT_GT((*l)[0].points.size(), 8000u);
  EXPECT_GT((*l)[0].quantile_percent, 0.0);
  EXPECT_LT((*l)[0].quantile_percent, 30.0);
}

TEST(BonePoints, RefusesAnImageOnAnotherGrid) {
  Ball b = MakeBall(0.5, 4, 4);
  b.image.grid.index_to_scanner(0, 3) += 2.0;
  auto points = ExtractBonePoints(b.labels, &b.image, {}, {}, Serial());
  ASSERT_FALSE(points.ok());
  EXPECT_EQ(points.status().reason(), "image-grid-mismatch");
}

}  // namespace
}  // namespace handkin
