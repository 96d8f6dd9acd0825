// The inspector's outlines: the projector's border on the table reprojects onto the projector
// image's border (through its own model, distortion included), and a mesh's footprint is the
// convex hull of its plan (brute force: every vertex inside, every hull vertex a mesh vertex).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "server/table_overlays.hpp"
#include "sim/shapes.hpp"

using namespace flowput;

namespace {

// Distance of a pixel from the image's outer border (the corner pixels' outer edges).
double border_distance(const Eigen::Vector2d& uv, const CameraModel& c) {
  const double x0 = -0.5, y0 = -0.5, x1 = c.width - 0.5, y1 = c.height - 0.5;
  return std::min({std::abs(uv.x() - x0), std::abs(uv.x() - x1), std::abs(uv.y() - y0), std::abs(uv.y() - y1)});
}

}  // namespace

TEST(TableOverlays, TheProjectorFrameReprojectsOntoTheImageBorder) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1, 1);
  for (int trial = 0; trial < 6; ++trial) {
    CameraModel c = CameraModel::from_fov(1280 + 64 * trial, 720 + 32 * trial, 0.7 + 0.05 * trial);
    if (trial % 2) c.distortion = Distortion{0.05 * u(rng), 0.01 * u(rng), 0.001 * u(rng), 0.001 * u(rng), 0};
    // Above the table, looking down at a point near the centre from an oblique place.
    const Eigen::Vector3f eye(0.3f * u(rng), -0.6f + 0.2f * u(rng), 1.2f + 0.2f * u(rng));
    const Pose T = look_at(eye, Eigen::Vector3f(0.1f * u(rng), 0.1f * u(rng), 0), Eigen::Vector3f(0, -1, 0));
    const int per_edge = 3 + trial;
    const std::vector<Eigen::Vector2f> frame = server::projector_frame_on_table(c, T, per_edge);
    ASSERT_EQ(frame.size(), static_cast<size_t>(4 * per_edge)) << "trial " << trial << ": every border ray meets the table";
    for (const Eigen::Vector2f& p : frame) {
      const Eigen::Vector3f p_proj = T.inverse() * Eigen::Vector3f(p.x(), p.y(), 0);
      const auto uv = c.project(p_proj.cast<double>());
      ASSERT_TRUE(uv.has_value());
      // float table points 1 m away (≈ 1e-7 m) and the iterative undistortion: far below 0.01 px.
      EXPECT_LT(border_distance(*uv, c), 0.01) << "trial " << trial;
    }
    // The first point is the top-left corner, the next along the top edge (clockwise in the image).
    const auto first = c.project((T.inverse() * Eigen::Vector3f(frame[0].x(), frame[0].y(), 0)).cast<double>());
    const auto second = c.project((T.inverse() * Eigen::Vector3f(frame[1].x(), frame[1].y(), 0)).cast<double>());
    EXPECT_NEAR(first->x(), -0.5, 0.01);
    EXPECT_NEAR(first->y(), -0.5, 0.01);
    EXPECT_GT(second->x(), first->x() + 1);
    EXPECT_NEAR(second->y(), -0.5, 0.01);
  }
}

TEST(TableOverlays, AProjectorLookingAwayFromTheTableHasNoFrame) {
  const CameraModel c = CameraModel::from_fov(1280, 720, 0.8);
  // Looking up from 1 m above the table, and looking down from under it.
  EXPECT_TRUE(server::projector_frame_on_table(c, look_at({0, 0, 1}, {0, 0, 2}, {0, -1, 0})).empty());
  EXPECT_TRUE(server::projector_frame_on_table(c, look_at({0, 0, -1}, {0, 0, -2}, {0, -1, 0})).empty());
}

TEST(TableOverlays, TheFootprintIsTheConvexHullOfThePlanCounterClockwise) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0, 1);
  for (int trial = 0; trial < 5; ++trial) {
    TriangleMesh m = trial % 2 ? sim::icosphere(0.03f + 0.01f * trial, 2) : sim::box(0.05f + 0.02f * trial, 0.03f + 0.01f * trial, 0.04f);
    const Eigen::Matrix3f R = Eigen::AngleAxisf(6.28f * u(rng), Eigen::Vector3f::UnitZ()).toRotationMatrix();
    for (Eigen::Vector3f& v : m.vertices) v = R * v + Eigen::Vector3f(0.1f * u(rng), 0.1f * u(rng), 0);
    const std::vector<Eigen::Vector2f> hull = server::footprint_hull(m);
    ASSERT_GE(hull.size(), 4u);
    for (size_t i = 0; i < hull.size(); ++i) {
      const Eigen::Vector2f a = hull[i], b = hull[(i + 1) % hull.size()];
      // Every vertex of the mesh is left of (or on) every counter-clockwise edge: 1e-6 m² of
      // float cross products.
      for (const Eigen::Vector3f& v : m.vertices) {
        const Eigen::Vector2f d = b - a, w = v.head<2>() - a;
        EXPECT_GE(d.x() * w.y() - d.y() * w.x(), -1e-6f) << "trial " << trial;
      }
      // and each hull vertex is a mesh vertex.
      float nearest = 1;
      for (const Eigen::Vector3f& v : m.vertices) nearest = std::min(nearest, (v.head<2>() - a).norm());
      EXPECT_LT(nearest, 1e-6f);
    }
  }
  {
    // A box's footprint is its rectangle: area sx × sy.
    const TriangleMesh b = sim::box(0.08f, 0.05f, 0.02f);
    const std::vector<Eigen::Vector2f> hull = server::footprint_hull(b);
    double area2 = 0;
    for (size_t i = 0; i < hull.size(); ++i) area2 += hull[i].x() * hull[(i + 1) % hull.size()].y() - hull[(i + 1) % hull.size()].x() * hull[i].y();
    EXPECT_NEAR(area2 / 2, 0.08 * 0.05, 1e-7);  // float vertices: ≈ 1e-8 m²
  }
}

TEST(TableOverlays, AFlatLineHasNoFootprint) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {0.1f, 0, 0}, {0.2f, 0, 0.05f}};
  m.triangles = {{0, 1, 2}};
  EXPECT_TRUE(server::footprint_hull(m).empty());
  EXPECT_TRUE(server::footprint_hull(TriangleMesh{}).empty());
}
