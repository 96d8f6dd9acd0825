#include <gtest/gtest.h>

#include "render/uv.hpp"

namespace flowput::render {
namespace {

// A 4 × 2 rectangle seen from above: its corners take the image's corners (u with +x, v = 0 at
// the largest y), a point inside is linear between them. Exact in float: the values are sums and
// quotients of small binary fractions.
TEST(TopViewUv, CornersAndInteriorFollowTheTopView) {
  TriangleMesh m;
  m.vertices = {{-1, 0, 0}, {3, 0, 0}, {3, 2, 0.5f}, {-1, 2, 0}, {0, 1.5f, 1}};
  const auto uv = top_view_uv(m);
  ASSERT_EQ(uv.size(), m.vertices.size());
  EXPECT_EQ(uv[0], Eigen::Vector2f(0, 1));
  EXPECT_EQ(uv[1], Eigen::Vector2f(1, 1));
  EXPECT_EQ(uv[2], Eigen::Vector2f(1, 0));
  EXPECT_EQ(uv[3], Eigen::Vector2f(0, 0));
  EXPECT_EQ(uv[4], Eigen::Vector2f(0.25f, 0.25f));
}

// A mesh with no extent in y (a strip) gets v = 0, not NaN.
TEST(TopViewUv, FlatExtentGivesZeroNotNan) {
  TriangleMesh m;
  m.vertices = {{0, 1, 0}, {2, 1, 0}, {1, 1, 1}};
  const auto uv = top_view_uv(m);
  for (const auto& t : uv) EXPECT_EQ(t.y(), 0.0f);
  EXPECT_EQ(uv[2].x(), 0.5f);
}

}  // namespace
}  // namespace flowput::render
