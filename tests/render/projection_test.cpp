#include "render/projection.hpp"

#include <gtest/gtest.h>

#include "sim/random.hpp"

namespace flowput::render {
namespace {

CameraModel projector() { return CameraModel::from_fov(1280, 800, 28.0 * M_PI / 180); }

CameraModel distorted() {
  CameraModel c = projector();
  c.cx += 13.5, c.cy -= 21.25, c.fy *= 1.01;
  c.distortion = {-0.12, 0.05, 0.0015, -0.001, 0.0};
  return c;
}

TEST(Projection, GlProjectionLandsOnTheOpenCvPixel) {
  // An identity: NDC = 2 (pixel + 0.5) / size − 1 for the pinhole model, so the pixel recovered
  // from clip space must equal CameraModel::project to float precision (1e-3 px at 1280 px).
  const CameraModel c = distorted();
  CameraModel pin = c;
  pin.distortion = {};
  const Eigen::Matrix4f P = gl_projection(pin, 0.05f, 10.0f);
  sim::SplitMix64 rng(7);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d p(rng.uniform(-0.6, 0.6), rng.uniform(-0.4, 0.4), rng.uniform(0.5, 3.0));
    const Eigen::Vector4f clip = P * Eigen::Vector4f(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()), 1);
    const float u = (clip.x() / clip.w() + 1) / 2 * pin.width - 0.5f, v = (clip.y() / clip.w() + 1) / 2 * pin.height - 0.5f;
    const Eigen::Vector2d want = *pin.project(p);
    EXPECT_NEAR(u, want.x(), 1e-3);
    EXPECT_NEAR(v, want.y(), 1e-3);
    EXPECT_GT(clip.z() / clip.w(), -1.0f);
    EXPECT_LT(clip.z() / clip.w(), 1.0f);
  }
  // Near and far planes map to -1 and 1.
  const Eigen::Vector4f n = P * Eigen::Vector4f(0, 0, 0.05f, 1), f = P * Eigen::Vector4f(0, 0, 10, 1);
  EXPECT_NEAR(n.z() / n.w(), -1, 1e-5);
  EXPECT_NEAR(f.z() / f.w(), 1, 1e-5);
}

TEST(Projection, UndistortedViewIsTheCameraItselfWithoutDistortion) {
  const CameraModel c = projector();
  const CameraModel p = undistorted_view(c);
  EXPECT_EQ(p.width, c.width);
  EXPECT_EQ(p.fx, c.fx);
  EXPECT_EQ(p.cx, c.cx);
}

TEST(Projection, DistortionMapSeesTheSameRay) {
  // Each projector pixel's map entry, unprojected through the pinhole, must be the projector
  // pixel's own ray (core's iterative undistortion): 1e-3 px agreement, and every entry must lie
  // inside the pinhole image (its margin is 2 px).
  const CameraModel c = distorted();
  const CameraModel pin = undistorted_view(c, 1.5f);
  EXPECT_TRUE(pin.distortion.is_zero());
  EXPECT_GT(pin.width, c.width);  // barrel distortion: the pinhole must see wider
  const std::vector<float> map = distortion_map(c, pin);
  ASSERT_EQ(map.size(), static_cast<size_t>(c.width) * c.height * 2);
  for (int v = 0; v < c.height; v += 37)
    for (int u = 0; u < c.width; u += 41) {
      const size_t i = (static_cast<size_t>(v) * c.width + u) * 2;
      const Eigen::Vector3d ray_pin = pin.pixel_ray(map[i], map[i + 1]);
      const Eigen::Vector2d back = *c.project(ray_pin);
      EXPECT_NEAR(back.x(), u, 1e-3);
      EXPECT_NEAR(back.y(), v, 1e-3);
      EXPECT_GE(map[i], 0.5f);
      EXPECT_LE(map[i], pin.width - 1.5f);
      EXPECT_GE(map[i + 1], 0.5f);
      EXPECT_LE(map[i + 1], pin.height - 1.5f);
    }
}

TEST(Projection, RejectsBadDepthRange) { EXPECT_THROW(gl_projection(projector(), 1.0f, 0.5f), std::invalid_argument); }

}  // namespace
}  // namespace flowput::render
