// perception/body_edges.hpp on a hand-made depth image, where what each pixel is, is known:
// which dropped pixels a body gets back and which it does not. (The same against the simulator's
// ground truth: TouchSim.AFingertipOnTheConvexPeakKeepsItsRimAndGoesDownWithinTwoFrames.)
#include <gtest/gtest.h>

#include <algorithm>
#include <stdexcept>

#include "perception/body_edges.hpp"

namespace flowput::perception {
namespace {

// A 10 × 10 image, identity pose (table frame = camera frame), rays (x, y, 1) with 1 mm per
// pixel at depth 1: a point's z is its depth, so "above the table" means depth > threshold.
struct Scene {
  DepthImage depth{10, 10, 0.0f};
  std::vector<Eigen::Vector3f> rays;
  Scene() {
    for (int y = 0; y < 10; ++y)
      for (int x = 0; x < 10; ++x) rays.emplace_back(0.001f * static_cast<float>(x), 0.001f * static_cast<float>(y), 1.0f);
  }
  static int at(int x, int y) { return y * 10 + x; }
  Eigen::Vector3f point(int i) const { return rays[static_cast<size_t>(i)] * depth.data[static_cast<size_t>(i)]; }
  Cluster body(const std::vector<int>& pixels) const {
    Cluster c;
    c.touches_border = true;
    for (int p : pixels) {
      c.pixels.push_back(p);
      c.points_table.push_back(point(p));
      c.bounds_table.extend(point(p));
    }
    return c;
  }
};

bool has(const Cluster& c, int p) { return std::find(c.pixels.begin(), c.pixels.end(), p) != c.pixels.end(); }

TEST(BodyEdges, GivesBackDroppedRimPixelsNextToTheBodyOnly) {
  Scene s;
  std::fill(s.depth.data.begin(), s.depth.data.end(), 1.0f);
  // The body: columns 0-2 of rows 2-6. Dropped (not kept) pixels beside it in column 3:
  //   (3, 4): 3 mm from its body neighbours, which are three (rows 3-5)  → given back;
  //   (3, 3): 20 mm deeper (a flying pixel mixed towards the background) → not;
  //   (3, 7): diagonal to the body's corner (2, 6) only: one body neighbour → not;
  //   (3, 5): at the table (height below the threshold)                  → not;
  //   (3, 2): kept by preprocess in another cluster                      → not.
  std::vector<int> body_px;
  for (int y = 2; y <= 6; ++y)
    for (int x = 0; x <= 2; ++x) body_px.push_back(Scene::at(x, y));
  s.depth.data[static_cast<size_t>(Scene::at(3, 4))] = 1.003f;
  s.depth.data[static_cast<size_t>(Scene::at(3, 3))] = 1.02f;
  s.depth.data[static_cast<size_t>(Scene::at(3, 5))] = 0.2f;
  // Everything else beyond column 3 is the table (depth 0.2 < threshold) or invalid.
  for (int y = 0; y < 10; ++y)
    for (int x = 4; x < 10; ++x) s.depth.data[static_cast<size_t>(Scene::at(x, y))] = x % 2 ? 0.2f : 0.0f;
  for (int x = 0; x < 10; ++x) {
    s.depth.data[static_cast<size_t>(Scene::at(x, 0))] = 0.2f;
    s.depth.data[static_cast<size_t>(Scene::at(x, 8))] = 0.2f;
    s.depth.data[static_cast<size_t>(Scene::at(x, 9))] = 0.2f;
  }
  s.depth.data[static_cast<size_t>(Scene::at(3, 7))] = 1.0f;
  s.depth.data[static_cast<size_t>(Scene::at(3, 6))] = 0.0f;  // no depth
  s.depth.data[static_cast<size_t>(Scene::at(3, 1))] = 0.2f;
  for (int x = 0; x <= 2; ++x) s.depth.data[static_cast<size_t>(Scene::at(x, 7))] = 0.2f, s.depth.data[static_cast<size_t>(Scene::at(x, 1))] = 0.2f;
  std::vector<int> kept = body_px;
  kept.push_back(Scene::at(3, 2));
  std::vector<Cluster> bodies{s.body(body_px)};
  BodyEdgeScratch scratch;
  const int added = attach_body_edges(s.depth, s.rays, Pose::Identity(), 0.5f, kept, bodies, BodyEdgeConfig{}, scratch);
  EXPECT_EQ(added, 1);
  EXPECT_TRUE(has(bodies[0], Scene::at(3, 4)));
  EXPECT_FALSE(has(bodies[0], Scene::at(3, 3)));
  EXPECT_FALSE(has(bodies[0], Scene::at(3, 7)));
  EXPECT_FALSE(has(bodies[0], Scene::at(3, 5)));
  EXPECT_FALSE(has(bodies[0], Scene::at(3, 2)));
  ASSERT_EQ(bodies[0].pixels.size(), bodies[0].points_table.size());
  EXPECT_LT((bodies[0].points_table.back() - s.point(Scene::at(3, 4))).norm(), 1e-6f);
  EXPECT_GE(bodies[0].bounds_table.max.z(), s.point(Scene::at(3, 4)).z()) << "the bounds grow with it";

  // With one body neighbour enough, the corner pixel (3, 7) joins too; off, nothing does.
  std::vector<Cluster> again{s.body(body_px)};
  BodyEdgeConfig one;
  one.min_body_neighbours = 1;
  EXPECT_EQ(attach_body_edges(s.depth, s.rays, Pose::Identity(), 0.5f, kept, again, one, scratch), 2);
  EXPECT_TRUE(has(again[0], Scene::at(3, 7)));
  std::vector<Cluster> off{s.body(body_px)};
  BodyEdgeConfig none;
  none.rings = 0;
  EXPECT_EQ(attach_body_edges(s.depth, s.rays, Pose::Identity(), 0.5f, kept, off, none, scratch), 0);

  // Body points that are an object's own do not count: (3, 4)'s neighbours all are here.
  std::vector<Cluster> held{s.body(body_px)};
  EXPECT_EQ(attach_body_edges(s.depth, s.rays, Pose::Identity(), 0.5f, kept, held, BodyEdgeConfig{}, scratch,
                              [](const Eigen::Vector3f&) { return true; }),
            0);
}

TEST(BodyEdges, RaysThatDoNotMatchTheImageAreAnError) {
  Scene s;
  std::vector<Cluster> bodies;
  BodyEdgeScratch scratch;
  s.rays.pop_back();
  EXPECT_THROW(attach_body_edges(s.depth, s.rays, Pose::Identity(), 0.5f, {}, bodies, BodyEdgeConfig{}, scratch), std::invalid_argument);
}

}  // namespace
}  // namespace flowput::perception
