// Models from clouds, clouds as frames, sensor-scaled thresholds.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "core/camera_model.hpp"
#include "core/depth_cloud.hpp"
#include "io/surface_sampling.hpp"
#include "perception/cloud_frame.hpp"
#include "perception/cloud_model.hpp"
#include "perception/sensor_scale.hpp"
#include "sim/shapes.hpp"

namespace flowput::perception {
namespace {

// A box cloud without normals (a "scan") → model: its tracking points lie on the true box and
// their normals are the box's face normals. Reference: the box itself (|x|, |y| ≤ 4 cm, 0 ≤ z ≤ 3 cm).
TEST(CloudModel, ModelFromABoxCloudLiesOnTheBoxWithItsNormals) {
  const TriangleMesh mesh = sim::box(0.08f, 0.06f, 0.03f);
  SurfaceSamplingConfig sc;
  sc.spacing = 0.003f;
  PointSet cloud = sample_surface(mesh, sc);
  const PointSet truth = cloud;  // with the true normals
  cloud.normals.clear();
  const ObjectModel m = model_from_cloud("box", cloud);
  ASSERT_GT(m.tracking().size(), 500u);
  const Aabb b = mesh.bounds();
  int off_surface = 0, wrong_normal = 0;
  for (size_t i = 0; i < m.tracking().size(); ++i) {
    const Eigen::Vector3f& p = m.tracking().points[i];
    // Distance to the box surface: the smallest distance to one of its six planes.
    const Eigen::Vector3f lo = p - b.min, hi = b.max - p;
    const float d = std::min(lo.cwiseAbs().minCoeff(), hi.cwiseAbs().minCoeff());
    // A surfel's corners reach 1.2 spacings from its point, so near the edges samples can stick
    // out by up to that; everywhere else they lie on the face (projected onto the local plane).
    if (d > 0.0036f) ++off_surface;
    // The nearest true sample's normal (face normal) against the estimated one: within 25°
    // except at edges, where the 16 neighbours straddle two faces.
    float best = 1e9f;
    size_t k = 0;
    for (size_t j = 0; j < truth.size(); ++j)
      if (const float e = (truth.points[j] - p).squaredNorm(); e < best) best = e, k = j;
    if (truth.normals[k].dot(m.tracking().normals[i]) < std::cos(25.0f * static_cast<float>(M_PI) / 180)) ++wrong_normal;
  }
  EXPECT_EQ(off_surface, 0);
  // The edges' share of the surface: 12 edges, a band of ~2 spacings on each side.
  EXPECT_LT(wrong_normal, static_cast<int>(m.tracking().size() / 5)) << m.tracking().size();
}

TEST(CloudModel, RestingFrameTurnsUpOntoZAndPutsTheBaseOnZero) {
  // Points of a box whose up is the file's -y (a camera-frame capture), based at y = 0.5.
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 1000; ++i)
    pts.emplace_back(0.01f * static_cast<float>(i % 10), 0.5f - 0.001f * static_cast<float>(i / 10), 1.0f + 0.001f * static_cast<float>(i % 7));
  const Pose T = resting_frame(pts, Eigen::Vector3f(0, -1, 0));
  EXPECT_NEAR((T.linear() * Eigen::Vector3f(0, -1, 0) - Eigen::Vector3f::UnitZ()).norm(), 0.0f, 1e-6f);
  float lo = 1e9f, hi = -1e9f;
  for (const auto& p : pts) lo = std::min(lo, (T * p).z()), hi = std::max(hi, (T * p).z());
  EXPECT_NEAR(lo, 0.0f, 1e-5f);
  EXPECT_NEAR(hi, 0.099f, 1e-4f);
  EXPECT_THROW(resting_frame(pts, Eigen::Vector3f::Zero()), std::invalid_argument);
}

TEST(CloudModel, TooFewPointsIsAnError) {
  PointSet few;
  for (int i = 0; i < 5; ++i) few.points.emplace_back(0.01f * static_cast<float>(i), 0, 0);
  EXPECT_THROW(estimate_normals(few), std::invalid_argument);
  EXPECT_THROW(model_from_cloud("few", few), std::invalid_argument);
}

// An organised cloud of a known camera: the fitted intrinsics are that camera's, depth and rays
// reproduce the points exactly.
TEST(CloudFrame, OrganisedCloudGivesBackItsCamera) {
  CameraModel cam;
  cam.width = 64, cam.height = 48, cam.fx = 60, cam.fy = 61, cam.cx = 31.5, cam.cy = 24;
  DepthImage depth(64, 48, 0.0f);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) depth.at(x, y) = (x + y) % 9 == 0 ? 0.0f : 0.8f + 0.002f * static_cast<float>(x);
  PointSet cloud = depth_to_points(depth, cam);
  cloud.width = 64, cloud.height = 48;
  for (size_t i = 0; i < depth.size(); ++i)
    if (depth.data[i] == 0) cloud.points[i] = Eigen::Vector3f::Constant(NAN);
  const CloudFrame f = frame_from_cloud(cloud);
  EXPECT_FALSE(f.virtual_camera);
  EXPECT_NEAR(f.camera.fx, 60, 1e-2);
  EXPECT_NEAR(f.camera.fy, 61, 1e-2);
  EXPECT_NEAR(f.camera.cx, 31.5, 1e-2);
  EXPECT_NEAR(f.camera.cy, 24, 1e-2);
  for (size_t i = 0; i < depth.size(); ++i) {
    EXPECT_EQ(f.depth.data[i], depth.data[i]);
    if (depth.data[i] > 0) {
      EXPECT_LT((f.rays[i] * f.depth.data[i] - cloud.points[i]).norm(), 1e-6f);
    }
  }
}

// An unorganised cloud: every point lands in a pixel whose ray through its depth is the point;
// the virtual pixel at the median depth is 0.8 × the point spacing.
TEST(CloudFrame, UnorganisedCloudIsProjectedIntoAVirtualCamera) {
  PointSet cloud;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 30; ++j) cloud.points.emplace_back(-0.1f + 0.005f * static_cast<float>(i), -0.07f + 0.005f * static_cast<float>(j), 0.6f);
  cloud.width = static_cast<int>(cloud.points.size()), cloud.height = 1;
  const CloudFrame f = frame_from_cloud(cloud);
  EXPECT_TRUE(f.virtual_camera);
  EXPECT_NEAR(f.pixel_at_median_depth, 0.8f * 0.005f, 1e-4f);
  EXPECT_EQ(f.valid, 1200);  // a finer image than the grid: no two points share a pixel
  const PointSet back = valid_points(f);
  ASSERT_EQ(back.size(), 1200u);
  for (const auto& p : back.points) {
    float best = 1e9f;
    for (const auto& q : cloud.points) best = std::min(best, (p - q).norm());
    EXPECT_LT(best, 1e-6f);
  }
  PointSet tiny;
  tiny.points.assign(10, Eigen::Vector3f(0, 0, 1));
  EXPECT_THROW(frame_from_cloud(tiny), std::invalid_argument);
}

// The scaled configs are the paper's for the reference sensor and grow with pixel and noise.
TEST(SensorScale, ReferenceSensorKeepsThePapersValuesAndANoisierOneWidensThem) {
  const PreprocessConfig ref = scaled_preprocess_config(kKinectV2At95cm);
  const PreprocessConfig def;
  EXPECT_FLOAT_EQ(ref.height_threshold, def.height_threshold);
  EXPECT_FLOAT_EQ(ref.neighbour_radius, def.neighbour_radius);
  EXPECT_FLOAT_EQ(ref.connect_distance, def.connect_distance);
  EXPECT_EQ(ref.min_cluster_points, def.min_cluster_points);
  EXPECT_FLOAT_EQ(scaled_recognition_config(kKinectV2At95cm).max_mean_distance, RecognitionConfig{}.max_mean_distance);
  // Kinect v1 at 1.5 m: σ_z = 1.2 + 1.9 · 1.1² = 3.5 mm (the noise model), pixel 1.5 / 525 m.
  EXPECT_NEAR(kinect_v1_sigma(1.5f), 0.0034990f, 1e-6f);
  const SensorScale v1{1.5f, 1.5f / 525, kinect_v1_sigma(1.5f)};
  const PreprocessConfig p = scaled_preprocess_config(v1);
  EXPECT_NEAR(p.height_threshold, 1.98f * 0.0034990f, 1e-6f);
  EXPECT_NEAR(p.neighbour_radius, 4 * 0.0034990f, 1e-6f);
  EXPECT_NEAR(scaled_recognition_config(v1).max_mean_distance, 1.19f * 0.0034990f, 1e-6f);  // 1.19 σ_z (1.5 mm at the reference)
}

}  // namespace
}  // namespace flowput::perception
