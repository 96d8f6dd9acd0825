#include "sim/rasterizer.hpp"

#include <gtest/gtest.h>

#include "sim/shapes.hpp"
#include "sim/simulator.hpp"

namespace flowput::sim {
namespace {

// The real Kinect v2 model (with its distortion) looking down from 95 cm, slightly tilted so that
// the table is not fronto-parallel: the analytic references below are then non-trivial.
RenderCamera downward_camera() {
  return RenderCamera(kinect_v2_camera(), look_at({0.03f, -0.12f, 0.95f}, {0, 0, 0}, -Eigen::Vector3f::UnitY()));
}

// Exact ray–plane depth (camera z) in double precision for pixel i.
double ray_plane_depth(const RenderCamera& cam, size_t i, const Eigen::Vector3d& n, double d) {
  const Eigen::Vector3d c = cam.T_world_camera.translation().cast<double>();
  const Eigen::Vector3d r = cam.T_world_camera.linear().cast<double>() * cam.rays[i].cast<double>();
  return -(n.dot(c) + d) / n.dot(r);  // t along a ray whose camera z is 1 = camera depth
}

TEST(Rasterizer, TablePlaneMatchesRayPlaneIntersection) {
  const RenderCamera cam = downward_camera();
  RenderScene scene;
  RenderPlane table;
  table.instance = 1;
  scene.planes.push_back(table);
  RenderTarget out;
  render(cam, scene, out);
  double worst = 0;
  for (size_t i = 0; i < out.depth.size(); ++i) {
    ASSERT_EQ(out.instance.data[i], 1);
    worst = std::max(worst, std::abs(out.depth.data[i] - ray_plane_depth(cam, i, {0, 0, 1}, 0)));
  }
  // Float arithmetic over ~1 m: a few micrometres; the target is 0.1 mm.
  EXPECT_LT(worst, 1e-4);
  EXPECT_LT(worst, 1e-5);
}

TEST(Rasterizer, FiniteTableShowsTheFloorBeyondItsEdge) {
  const RenderCamera cam = downward_camera();
  RenderScene scene;
  RenderPlane table;
  table.half_x = 0.3f;
  table.half_y = 0.2f;
  table.instance = 1;
  RenderPlane floor;
  floor.T_world_plane = planar_pose(0, 0, -0.75f, 0);
  floor.instance = 2;
  scene.planes = {table, floor};
  RenderTarget out;
  render(cam, scene, out);
  const Eigen::Vector3f c = cam.T_world_camera.translation();
  for (size_t i = 0; i < out.depth.size(); i += 37) {
    const Eigen::Vector3f r = cam.T_world_camera.linear() * cam.rays[i];
    const float t_table = -c.z() / r.z();
    const Eigen::Vector3f p = c + t_table * r;
    const bool on_table = std::abs(p.x()) <= 0.3f && std::abs(p.y()) <= 0.2f;
    EXPECT_EQ(out.instance.data[i], on_table ? 1 : 2) << "pixel " << i;
    const double expect = on_table ? ray_plane_depth(cam, i, {0, 0, 1}, 0) : ray_plane_depth(cam, i, {0, 0, 1}, 0.75);
    EXPECT_NEAR(out.depth.data[i], expect, 1e-4);
  }
}

// Slab-method ray–box intersection (the box given by its min and max corners, world frame).
std::optional<double> ray_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  double t0 = 0, t1 = 1e9;
  for (int a = 0; a < 3; ++a) {
    const double inv = 1.0 / d[a];
    double ta = (lo[a] - o[a]) * inv, tb = (hi[a] - o[a]) * inv;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1) return std::nullopt;
  return t0;
}

TEST(Rasterizer, BoxMatchesRayBoxIntersection) {
  const RenderCamera cam = downward_camera();
  const TriangleMesh cube = box(0.12f, 0.08f, 0.05f, 0.01f);
  RenderScene scene;
  const Pose T_world_box = planar_pose(0.05f, 0.02f, 0, 0);  // axis-aligned, so the slab test applies
  scene.meshes.push_back({&cube, T_world_box, 7, true});
  RenderTarget out;
  render(cam, scene, out);
  const Eigen::Vector3d lo(0.05 - 0.06, 0.02 - 0.04, 0), hi(0.05 + 0.06, 0.02 + 0.04, 0.05);
  const Eigen::Vector3d c = cam.T_world_camera.translation().cast<double>();
  int both = 0, disagree = 0;
  double worst = 0;
  for (size_t i = 0; i < out.depth.size(); ++i) {
    const Eigen::Vector3d r = cam.T_world_camera.linear().cast<double>() * cam.rays[i].cast<double>();
    const auto t = ray_box(c, r, lo, hi);
    const bool hit = out.instance.data[i] == 7;
    if (t && hit) {
      ++both;
      worst = std::max(worst, std::abs(out.depth.data[i] - *t));
    } else if (t.has_value() != hit) {
      ++disagree;
    }
  }
  EXPECT_GT(both, 1000);  // a 12 × 8 cm box at 0.9 m covers ≈ 45 × 30 pixels plus its sides
  // Planar faces: the depth of a covered pixel is exact (ray–plane), float precision.
  EXPECT_LT(worst, 1e-4);
  // Coverage may differ only on the silhouette, where the pixel centre is within a fraction of
  // a pixel of an edge: a thin rim, a few per cent of the pixels at most.
  EXPECT_LT(disagree, both / 20);
}

TEST(Rasterizer, SphereMatchesRaySphereIntersection) {
  const RenderCamera cam = downward_camera();
  // Subdivision 5: 20480 faces; the chord sagitta is r·(1 − cos θ) with θ ≈ 0.02 rad, about
  // 0.01 mm for r = 5 cm, well inside the 0.1 mm target.
  const float radius = 0.05f;
  const TriangleMesh sphere = icosphere(radius, 5);
  RenderScene scene;
  const Eigen::Vector3f centre(-0.1f, 0.05f, 0.06f);
  scene.meshes.push_back({&sphere, make_pose(Eigen::Matrix3f::Identity(), centre), 9, true});
  RenderTarget out;
  render(cam, scene, out);
  const Eigen::Vector3d c = cam.T_world_camera.translation().cast<double>();
  int both = 0, disagree = 0;
  double worst = 0;
  for (size_t i = 0; i < out.depth.size(); ++i) {
    const Eigen::Vector3d r = cam.T_world_camera.linear().cast<double>() * cam.rays[i].cast<double>();
    // |c + t r - centre|² = R²
    const Eigen::Vector3d oc = c - centre.cast<double>();
    const double A = r.dot(r), B = 2 * oc.dot(r), C = oc.dot(oc) - radius * radius;
    const double disc = B * B - 4 * A * C;
    const bool analytic = disc > 0;
    const bool hit = out.instance.data[i] == 9;
    if (analytic && hit) {
      const double t = (-B - std::sqrt(disc)) / (2 * A);
      // Away from the rim (where the ray grazes and a tiny chord error becomes a large depth
      // error), the tessellated sphere must agree to 0.1 mm.
      const Eigen::Vector3d p = c + t * r;
      const double cos_inc = std::abs((p - centre.cast<double>()).normalized().dot(r.normalized()));
      if (cos_inc > 0.3) {
        ++both;
        worst = std::max(worst, std::abs(out.depth.data[i] - t));
      }
    } else if (analytic != hit) {
      ++disagree;
    }
  }
  EXPECT_GT(both, 1000);
  EXPECT_LT(worst, 1e-4);
  EXPECT_LT(disagree, both / 10);
}

TEST(Rasterizer, NearerSurfaceWinsAndCountsTheWholeSilhouette) {
  const RenderCamera cam = downward_camera();
  const TriangleMesh low = box(0.2f, 0.2f, 0.02f), high = box(0.05f, 0.05f, 0.05f);
  RenderScene scene;
  scene.meshes.push_back({&low, planar_pose(0, 0, 0, 0), 3, true});
  scene.meshes.push_back({&high, planar_pose(0, 0, 0.02f, 0.3f), 4, true});  // standing on the low box
  RenderTarget out;
  render(cam, scene, out);
  int visible_low = 0, visible_high = 0;
  for (auto id : out.instance.data) visible_low += id == 3, visible_high += id == 4;
  // The tall box stands on the low one's middle: all of it is visible, part of the low one is not.
  EXPECT_EQ(visible_high, out.px_count_all[1]);
  EXPECT_LT(visible_low, out.px_count_all[0]);
  EXPECT_GT(visible_low, out.px_count_all[0] / 2);
  // The bounding boxes enclose what is visible.
  const auto& b = out.bbox_all[1];
  for (int y = 0; y < out.instance.height; ++y)
    for (int x = 0; x < out.instance.width; ++x)
      if (out.instance.at(x, y) == 4) {
        EXPECT_GE(x, b[0]);
        EXPECT_LT(x, b[0] + b[2]);
        EXPECT_GE(y, b[1]);
        EXPECT_LT(y, b[1] + b[3]);
      }
}

TEST(Rasterizer, NothingHitGivesZeroDepth) {
  const RenderCamera cam = downward_camera();
  RenderTarget out;
  render(cam, RenderScene{}, out);
  for (size_t i = 0; i < out.depth.size(); ++i) {
    EXPECT_EQ(out.depth.data[i], 0.0f);
    EXPECT_EQ(out.instance.data[i], 0);
  }
}

}  // namespace
}  // namespace flowput::sim
