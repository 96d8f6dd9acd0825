// Points above the table under them (perception/table_relative.hpp): the subtraction per pixel,
// bodies left in the plane's frame, and the table under a point read at the pixel it projects to.
#include "perception/table_relative.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace flowput::perception {
namespace {

TEST(TableRelative, PointsLoseTheTableHeightAtTheirPixelAndBodiesStayInThePlaneFrame) {
  const int w = 40, h = 30;
  std::vector<float> heights(static_cast<size_t>(w * h));
  for (size_t i = 0; i < heights.size(); ++i) heights[i] = -0.003f + 1e-5f * static_cast<float>(i % 97);  // every pixel its own
  heights[5] = std::nanf("");                                                                          // unmodelled: 0
  PreprocessResult pre;
  Cluster object, body;
  for (const int px : {5, 17, 230, 611}) {
    object.pixels.push_back(px);
    object.points_table.emplace_back(0.01f * px, 0.02f, 0.012f);
    object.bounds_table.extend(object.points_table.back());
    pre.above_pixels.push_back(px);
    pre.above_points_table.push_back(object.points_table.back());
  }
  body.touches_border = true;
  body.pixels = {900, 901};
  body.points_table = {{0.1f, 0.1f, 0.05f}, {0.11f, 0.1f, 0.051f}};
  pre.clusters = {object, body};
  points_above_table(pre, heights);
  for (size_t i = 0; i < object.pixels.size(); ++i) {
    const float hp = i == 0 ? 0.0f : heights[static_cast<size_t>(object.pixels[i])];
    EXPECT_FLOAT_EQ(pre.clusters[0].points_table[i].z(), object.points_table[i].z() - hp);
    EXPECT_FLOAT_EQ(pre.above_points_table[i].z(), object.points_table[i].z() - hp);
    EXPECT_FLOAT_EQ(pre.clusters[0].points_table[i].x(), object.points_table[i].x());
  }
  // The box is the moved points' box.
  float lo = 1, hi = -1;
  for (const auto& p : pre.clusters[0].points_table) lo = std::min(lo, p.z()), hi = std::max(hi, p.z());
  EXPECT_FLOAT_EQ(pre.clusters[0].bounds_table.min.z(), lo);
  EXPECT_FLOAT_EQ(pre.clusters[0].bounds_table.max.z(), hi);
  EXPECT_EQ(pre.clusters[1].points_table, body.points_table);
  // No model: nothing moves. A pixel outside the model: an error naming it.
  PreprocessResult same = pre;
  points_above_table(same, {});
  EXPECT_EQ(same.above_points_table, pre.above_points_table);
  pre.above_pixels[1] = w * h;
  EXPECT_THROW(points_above_table(pre, heights), std::invalid_argument);
}

TEST(TableRelative, TheTableUnderAPointIsTheModelAtThePixelItProjectsTo) {
  const CameraModel camera = CameraModel::from_fov(64, 48, 1.2);
  const Pose T_table_camera = look_at({0.02f, -0.05f, 0.9f}, {0, 0, 0}, -Eigen::Vector3f::UnitY());
  const Pose T_camera_table = T_table_camera.inverse();
  std::vector<float> heights(static_cast<size_t>(camera.width * camera.height));
  for (size_t i = 0; i < heights.size(); ++i) heights[i] = 1e-4f * static_cast<float>(i);
  for (const auto& [u, v] : std::vector<std::pair<int, int>>{{3, 4}, {31, 22}, {60, 45}}) {
    // The table point seen at pixel (u, v) at 2 mm above the plane (any height along the ray projects there).
    const Eigen::Vector3f ray = T_table_camera.linear() * camera.pixel_ray(u, v).cast<float>();
    const Eigen::Vector3f c = T_table_camera.translation();
    const Eigen::Vector3f p = c + ray * ((0.002f - c.z()) / ray.z());
    EXPECT_FLOAT_EQ(table_height_under(p, camera, T_camera_table, heights), heights[static_cast<size_t>(v * camera.width + u)]);
  }
  EXPECT_EQ(table_height_under({5.0f, 0, 0}, camera, T_camera_table, heights), 0.0f);  // outside the image
  EXPECT_EQ(table_height_under({0, 0, 2.0f}, camera, T_camera_table, heights), 0.0f);  // behind the camera
  EXPECT_EQ(table_height_under({0, 0, 0}, camera, T_camera_table, {}), 0.0f);          // no model
}

}  // namespace
}  // namespace flowput::perception
