// Points above the table under them (perception/table_relative.hpp): the subtraction per pixel,
// bodies left in the plane's frame, and the table under a point read at the pixel it projects to.
#include "perception/table_relative.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <stdexcept>
#include <vector>

#include "core/depth_cloud.hpp"
#include "sim/random.hpp"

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
  points_above_table(pre, TableUnder{heights});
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
  points_above_table(same, TableUnder{});
  EXPECT_EQ(same.above_points_table, pre.above_points_table);
  pre.above_pixels[1] = w * h;
  EXPECT_THROW(points_above_table(pre, TableUnder{heights}), std::invalid_argument);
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
    EXPECT_FLOAT_EQ(table_height_under(p, camera, T_camera_table, TableUnder{heights}), heights[static_cast<size_t>(v * camera.width + u)]);
  }
  EXPECT_EQ(table_height_under({5.0f, 0, 0}, camera, T_camera_table, TableUnder{heights}), 0.0f);  // outside the image
  EXPECT_EQ(table_height_under({0, 0, 2.0f}, camera, T_camera_table, TableUnder{heights}), 0.0f);  // behind the camera
  EXPECT_EQ(table_height_under({0, 0, 0}, camera, T_camera_table, TableUnder{}), 0.0f);          // no model
}

// With the model's σ and learned flags: a height within its standard error is the plane (0), a
// larger one loses that error (beyond_error's identities). On a flat table learned from white
// noise, with a block standing from the start, the table under every pixel is then the plane
// nearly everywhere, and exactly under the block: neither the model's noise nor its fill-in
// under the block (lifted by the block's own lowest cells) moves a point.
TEST(TableRelative, TheTableUnderAPixelIsTheModelLessItsStandardError) {
  EXPECT_EQ(beyond_error(0.0004f, 0.0005f), 0.0f);
  EXPECT_EQ(beyond_error(-0.0004f, 0.0005f), 0.0f);
  EXPECT_FLOAT_EQ(beyond_error(0.003f, 0.0005f), 0.0025f);
  EXPECT_FLOAT_EQ(beyond_error(-0.003f, 0.0005f), -0.0025f);
  EXPECT_FLOAT_EQ(beyond_error(0.003f, -1.0f), 0.003f);  // a negative error counts as none
  const CameraModel camera = CameraModel::from_fov(256, 212, 1.2);
  const std::vector<Eigen::Vector3f> rays = pixel_rays(camera);
  TableModelConfig cfg;
  for (const uint64_t seed : {11u, 12u, 13u}) {
    // A camera 0.8–1 m above the table, white noise of σ 1.3 mm on the depth (a Kinect v2 at
    // 1 m), a 4 × 4 cm block 3 cm high standing from the start at a place of the seed.
    sim::SplitMix64 rng{seed};
    const Pose T_table_camera = look_at({rng.uniform(-0.05f, 0.05f), rng.uniform(-0.1f, 0.0f), rng.uniform(0.8f, 1.0f)}, {0, 0, 0}, -Eigen::Vector3f::UnitY());
    const Pose T_camera_table = T_table_camera.inverse();
    const Eigen::Vector2f block(rng.uniform(-0.2f, 0.2f), rng.uniform(-0.15f, 0.15f));
    auto on_block = [&](const Eigen::Vector3f& p) { return (p.head<2>() - block).cwiseAbs().maxCoeff() < 0.02f; };
    std::vector<DepthImage> frames;
    for (int k = 0; k < cfg.learn_frames; ++k) {
      DepthImage d(camera.width, camera.height);
      for (size_t i = 0; i < rays.size(); ++i) {
        const Eigen::Vector3f o = T_table_camera.translation(), r = T_table_camera.linear() * rays[i];
        const Eigen::Vector3f top = o + r * ((0.03f - o.z()) / r.z());
        const Eigen::Vector3f p = on_block(top) ? top : Eigen::Vector3f(o + r * (-o.z() / r.z()));
        d.data[i] = (T_camera_table * p).z() + 0.0013f * rng.gaussian();
      }
      frames.push_back(std::move(d));
    }
    TableModel model(camera, cfg);
    std::optional<Pose> T = T_table_camera;
    model.learn(frames, T);
    ASSERT_TRUE(model.status().ok) << model.status().message;
    const TableUnder under{model.heights(), &model};
    int filled = 0, moved = 0, filled_lifted = 0;
    for (size_t i = 0; i < rays.size(); ++i) {
      const float h = model.heights()[i], u = under.at(static_cast<int>(i));
      const float error = model.learned(i) ? model.sigma(i) / std::sqrt(static_cast<float>(cfg.learn_frames)) : model.sigma(i);
      EXPECT_FLOAT_EQ(u, beyond_error(h, error)) << "pixel " << i;
      moved += u != 0;
      if (!model.learned(i)) {
        ++filled;
        filled_lifted += std::abs(h) > 1e-4f;
        EXPECT_EQ(u, 0.0f) << "pixel " << i << ": the fill-in under the block (" << h * 1e3f << " mm) moves no point";
      }
    }
    EXPECT_GT(filled, 0) << "the block's pixels are filled in";
    // The noise of a learned pixel's mean is ≈ 1.3 mm / √10 ≈ 0.4 mm on a smooth table of far
    // less (table_model_test: within 0.1 σ): beyond its error at under 1 % of the pixels.
    EXPECT_LT(moved, static_cast<int>(rays.size()) / 100) << "seed " << seed << ": a flat table is the plane nearly everywhere";
    std::printf("seed %llu: %d filled pixels (%d of them off the plane by > 0.1 mm), %d of %zu pixels off the plane\n",
                static_cast<unsigned long long>(seed), filled, filled_lifted, moved, rays.size());
  }
}

}  // namespace
}  // namespace flowput::perception
