#include "core/geometry/triangle_mesh.h"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

namespace handkin {
namespace {

// A binary STL of the axis-aligned box [0,a]x[0,b]x[0,c], outward-facing.
std::vector<uint8_t> BoxStl(float a, float b, float c) {
  const float v[8][3] = {{0, 0, 0}, {a, 0, 0}, {a, b, 0}, {0, b, 0},
                         {0, 0, c}, {a, 0, c}, {a, b, c}, {0, b, c}};
  const int f[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                        {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
  std::vector<uint8_t> bytes(84 + 12 * 50, 0);
  const uint32_t n = 12;
  std::memcpy(bytes.data() + 80, &n, 4);
  for (int t = 0; t < 12; ++t) {
    for (int k = 0; k < 3; ++k)
      std::memcpy(bytes.data() + 84 + 50 * t + 12 + 12 * k, v[f[t][k]], 12);
  }
  return bytes;
}

TEST(TriangleMesh, BoxVolumeAndCentroid) {
  auto mesh = ParseBinaryStl(BoxStl(2, 3, 4));
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  EXPECT_EQ(mesh->vertices.size(), 8u);  // shared corners merged
  EXPECT_NEAR(mesh->SignedVolume(), 24.0, 1e-9);
  EXPECT_TRUE(mesh->SolidCentroid().isApprox(Eigen::Vector3d(1, 1.5, 2), 1e-9));
  mesh->Scale(10);
  EXPECT_NEAR(mesh->SignedVolume(), 24000.0, 1e-6);
}

TEST(TriangleMesh, TruncatedStlIsRefused) {
  auto bytes = BoxStl(1, 1, 1);
  bytes.resize(bytes.size() - 10);
  auto mesh = ParseBinaryStl(bytes);
  ASSERT_FALSE(mesh.ok());
  EXPECT_EQ(mesh.status().reason(), "stl-invalid");
  EXPECT_FALSE(ParseBinaryStl(std::vector<uint8_t>(20, 0)).ok());
}

}  // namespace
}  // namespace handkin
