#include "perception/scene_pixels.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/camera_model.hpp"
#include "core/depth_cloud.hpp"
#include "perception/preprocess.hpp"

namespace flowput::perception {
namespace {

// A small camera with strong lens distortion (barrel, tangential), tilted 25° and turned 10°
// over the table: its rays are not a rectangular grid, so a rectangle taken from the intrinsics
// alone would cut pixels off; RayBounds reads the rays.
struct Rig {
  CameraModel camera;
  Pose T_table_camera = Pose::Identity();
  std::vector<Eigen::Vector3f> rays;
  Rig() {
    camera = CameraModel::from_fov(96, 72, 75.0 * M_PI / 180);
    camera.distortion.k1 = -0.28, camera.distortion.k2 = 0.09, camera.distortion.p1 = 0.002, camera.distortion.p2 = -0.0015;
    rays = pixel_rays(camera);
    // Camera looking down (its z along the table's −z), then tilted and turned.
    const Eigen::Matrix3f down = Eigen::AngleAxisf(static_cast<float>(M_PI), Eigen::Vector3f::UnitX()).toRotationMatrix();
    T_table_camera.linear() = Eigen::AngleAxisf(0.17f, Eigen::Vector3f::UnitZ()).toRotationMatrix() *
                              Eigen::AngleAxisf(0.44f, Eigen::Vector3f::UnitX()).toRotationMatrix() * down;
    T_table_camera.translation() = Eigen::Vector3f(0.03f, -0.35f, 0.85f);
  }
};

// A frame of points on the rays: every pixel at a random range, 80 % of them kept (ascending).
struct Frame {
  std::vector<Eigen::Vector3f> points;
  std::vector<int> pixels;
};
Frame random_frame(const Rig& rig, std::mt19937& rng) {
  std::uniform_real_distribution<float> depth(0.3f, 1.2f), keep(0, 1);
  Frame f;
  for (size_t i = 0; i < rig.rays.size(); ++i) {
    if (keep(rng) > 0.8f) continue;
    f.pixels.push_back(static_cast<int>(i));
    f.points.push_back(rig.T_table_camera * (rig.rays[i] * depth(rng)));
  }
  return f;
}

TEST(ScenePixels, BoxCropIsTheWholeFramePassOnADistortedTiltedCamera) {
  // Reference: points_in_box over every point (preprocess.hpp). The windowed crop must give the
  // same points in the same order — exactly, no tolerance: it applies the same test to a superset.
  const Rig rig;
  const RayBounds bounds(rig.rays, rig.camera.width, rig.camera.height, rig.T_table_camera);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> unit(0, 1);
  int nonempty = 0, narrow = 0;
  std::vector<Eigen::Vector3f> got;
  for (int frame = 0; frame < 4; ++frame) {
    const Frame f = random_frame(rig, rng);
    const ScenePixels scene{&f.points, &f.pixels, &bounds};
    for (int trial = 0; trial < 100; ++trial) {
      // A box of 1–20 cm around a random frame point (so that it holds points), random yaw and tilt.
      const Eigen::Vector3f& at = f.points[static_cast<size_t>(unit(rng) * static_cast<float>(f.points.size() - 1))];
      Aabb box;
      const Eigen::Vector3f half(0.005f + 0.1f * unit(rng), 0.005f + 0.1f * unit(rng), 0.005f + 0.1f * unit(rng));
      box.extend(-half), box.extend(half);
      Pose T = Pose::Identity();
      T.linear() = (Eigen::AngleAxisf(6.3f * unit(rng), Eigen::Vector3f::UnitZ()) * Eigen::AngleAxisf(unit(rng), Eigen::Vector3f::UnitX()))
                       .toRotationMatrix();
      T.translation() = at + 0.05f * Eigen::Vector3f(unit(rng) - 0.5f, unit(rng) - 0.5f, unit(rng) - 0.5f);
      const float margin = 0.02f * unit(rng);
      const std::vector<Eigen::Vector3f> want = points_in_box(f.points, box, T, margin);
      points_in_box(scene, box, T, margin, got);
      ASSERT_EQ(got.size(), want.size()) << "trial " << trial;
      for (size_t i = 0; i < want.size(); ++i) ASSERT_EQ(got[i], want[i]) << "trial " << trial << " point " << i;
      nonempty += !want.empty();
      const PixelRect r = bounds.rect_of_box(box, T, margin);
      narrow += (r.row1 - r.row0 + 1) * (r.col1 - r.col0 + 1) < rig.camera.width * rig.camera.height / 4;
    }
  }
  // The comparison means something only if the boxes hold points and the windows are not the
  // whole image.
  EXPECT_GT(nonempty, 350);
  EXPECT_GT(narrow, 200);
}

TEST(ScenePixels, EveryPointInAConeFromTheCameraIsInItsRectangle) {
  // The confidence's test (tracker.cpp): d = p − camera, inside when u0·dz ≤ d.x ≤ u1·dz and
  // v0·dz ≤ d.y ≤ v1·dz with dz = −d.z > 0. Every point passing it must lie on a pixel of the
  // cone's rectangle (brute force over all points).
  const Rig rig;
  const RayBounds bounds(rig.rays, rig.camera.width, rig.camera.height, rig.T_table_camera);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> unit(0, 1);
  const Frame f = random_frame(rig, rng);
  const Eigen::Vector3f cam = bounds.camera_position_table();
  EXPECT_EQ(cam, rig.T_table_camera.translation());
  int inside_total = 0;
  for (int trial = 0; trial < 300; ++trial) {
    // Directions around a random frame point's, 0.5–20 cm wide at 1 m.
    const Eigen::Vector3f& at = f.points[static_cast<size_t>(unit(rng) * static_cast<float>(f.points.size() - 1))];
    const Eigen::Vector3f d0 = at - cam;
    const float uc = d0.x() / -d0.z(), vc = d0.y() / -d0.z();
    const float u0 = uc - 0.1f * unit(rng) - 0.0025f, u1 = uc + 0.1f * unit(rng) + 0.0025f;
    const float v0 = vc - 0.1f * unit(rng) - 0.0025f, v1 = vc + 0.1f * unit(rng) + 0.0025f;
    const Eigen::Vector3f edges[4] = {{u0, v0, -1.0f}, {u1, v0, -1.0f}, {u0, v1, -1.0f}, {u1, v1, -1.0f}};
    const PixelRect r = bounds.rect_of_cone(edges, 4);
    for (size_t i = 0; i < f.points.size(); ++i) {
      const Eigen::Vector3f d = f.points[i] - cam;
      const float dz = -d.z();
      if (!(dz > 1e-3f) || d.x() < u0 * dz || d.x() > u1 * dz || d.y() < v0 * dz || d.y() > v1 * dz) continue;
      ++inside_total;
      const int row = f.pixels[i] / rig.camera.width, col = f.pixels[i] % rig.camera.width;
      ASSERT_TRUE(row >= r.row0 && row <= r.row1 && col >= r.col0 && col <= r.col1)
          << "trial " << trial << ": pixel (" << col << ", " << row << ") outside rows " << r.row0 << ".." << r.row1 << " columns "
          << r.col0 << ".." << r.col1;
    }
  }
  EXPECT_GT(inside_total, 3000);
}

TEST(ScenePixels, ForEachInVisitsExactlyThePixelsOfTheRectangleAscending) {
  // Against brute force over the pixel list, for rectangles of every shape, whole rows included.
  const Rig rig;
  const RayBounds bounds(rig.rays, rig.camera.width, rig.camera.height, rig.T_table_camera);
  std::mt19937 rng(3);
  const Frame f = random_frame(rig, rng);
  const ScenePixels scene{&f.points, &f.pixels, &bounds};
  const int w = rig.camera.width, h = rig.camera.height;
  std::uniform_int_distribution<int> row(0, h - 1), col(0, w - 1);
  for (int trial = 0; trial < 200; ++trial) {
    PixelRect r{row(rng), row(rng), col(rng), col(rng)};
    if (trial % 5 == 0) r.col0 = 0, r.col1 = w - 1;  // whole rows: one run
    if (trial % 7 == 0) std::swap(r.row0, r.row1);   // empty ones too (some)
    std::vector<size_t> want, got;
    for (size_t i = 0; i < f.pixels.size(); ++i) {
      const int y = f.pixels[i] / w, x = f.pixels[i] % w;
      if (y >= r.row0 && y <= r.row1 && x >= r.col0 && x <= r.col1) want.push_back(i);
    }
    scene.for_each_in(r, [&](size_t i) { got.push_back(i); });
    ASSERT_EQ(got, want) << "trial " << trial;
  }
}

TEST(ScenePixels, DegenerateInput) {
  const Rig rig;
  const RayBounds bounds(rig.rays, rig.camera.width, rig.camera.height, rig.T_table_camera);
  // A box around the camera centre: a corner behind the camera plane, so the whole image.
  Aabb box;
  box.extend(Eigen::Vector3f::Constant(-0.05f)), box.extend(Eigen::Vector3f::Constant(0.05f));
  Pose at_camera = Pose::Identity();
  at_camera.translation() = rig.T_table_camera.translation();
  const PixelRect all = bounds.rect_of_box(box, at_camera, 0.0f);
  EXPECT_EQ(all.row0, 0);
  EXPECT_EQ(all.row1, rig.camera.height - 1);
  EXPECT_EQ(all.col0, 0);
  EXPECT_EQ(all.col1, rig.camera.width - 1);
  // A box far outside the field of view reaches no pixel.
  Pose aside = Pose::Identity();
  aside.translation() = Eigen::Vector3f(5.0f, 5.0f, 0.0f);
  EXPECT_TRUE(bounds.rect_of_box(box, aside, 0.0f).empty());
  // An invalid (empty) box, an empty scene, a scene without its pixels.
  EXPECT_TRUE(bounds.rect_of_box(Aabb{}, aside, 0.01f).empty());
  std::vector<Eigen::Vector3f> none, out{Eigen::Vector3f::Zero()};
  std::vector<int> no_pixels;
  points_in_box(ScenePixels{&none, &no_pixels, &bounds}, box, at_camera, 0.0f, out);
  EXPECT_TRUE(out.empty());
  const std::vector<Eigen::Vector3f> one{rig.T_table_camera.translation() + Eigen::Vector3f(0, 0, -0.01f)};
  points_in_box(ScenePixels{&one, nullptr, &bounds}, box, at_camera, 0.0f, out);  // not usable: the whole-frame pass
  EXPECT_EQ(out.size(), 1u);
  EXPECT_THROW(RayBounds(rig.rays, rig.camera.width + 1, rig.camera.height, rig.T_table_camera), std::invalid_argument);
}

}  // namespace
}  // namespace flowput::perception
