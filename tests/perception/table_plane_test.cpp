#include "perception/table_plane.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "core/depth_cloud.hpp"
#include "sim/simulator.hpp"
#if FLOWPUT_HAVE_PCD
#include "io/pcd_io.hpp"
#endif

namespace flowput::perception {
namespace {

const std::filesystem::path kData = FLOWPUT_SHARED_DATA_DIR;

float angle_deg(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return static_cast<float>(std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0f, 1.0f)) * 180.0 / M_PI);
}

// The true table plane in the camera frame: z = 0 of the world (= table) frame.
Plane true_plane(const BopFrame& f) { return Plane::from_pose(f.T_camera_world); }

// Tolerances, from the noise: the Kinect v2 model has σ ≈ 1.3 mm at 0.95 m (1 mm steps), a 20 %
// share of it a smooth per-frame wobble in cells of 64 px (≈ 17 cm). Some 150 000 table points
// over ±0.5 m give a white-noise normal error of σ / (√N · 0.3 m) ≈ 1e-5 rad; the wobble's ≈ 50
// independent cells give ≈ 0.25 mm / (√50 · 0.3 m) ≈ 1e-4 rad = 0.007°, and an offset error of
// ≈ 0.04 mm. 0.1° and 1 mm leave an order of magnitude for clutter near the band's edge.
constexpr float kNormalTolDeg = 0.1f;
constexpr float kOffsetTolM = 0.001f;

// A named oracle: the fit's accuracy is measured against the simulator's true plane, so the
// table must be that plane — the ideal kinect_v2 preset, named here whatever the default preset
// is. On the real_desk preset the table sags, the camera's bias field bends it and the drift
// moves it: no one plane is the truth to a millimetre there; the table model's refit of the pose
// onto such a table is tested in table_model_test.cpp.
sim::Simulator ideal_table(const char* scenario) {
  return sim::Simulator(sim::load_scenario(sim::resolve_scenario(scenario), {"camera.noise.preset=kinect_v2"}));
}

void expect_matches_truth(const TablePlaneFit& fit, const BopFrame& f) {
  ASSERT_TRUE(fit.ok) << fit.reason;
  const Plane truth = true_plane(f);
  EXPECT_LT(angle_deg(fit.plane_camera.normal, truth.normal), kNormalTolDeg);
  EXPECT_NEAR(fit.plane_camera.d, truth.d, kOffsetTolM);  // the camera's height above the table
  // The pose says the same: its z axis is the normal, its origin on the plane, on the optical axis.
  EXPECT_LT(angle_deg(fit.T_camera_table.linear().col(2), f.T_camera_world.linear().col(2)), kNormalTolDeg);
  EXPECT_NEAR(truth.signed_distance(fit.T_camera_table.translation()), 0.0f, kOffsetTolM);
  EXPECT_NEAR(fit.T_camera_table.translation().x(), 0.0f, 1e-5f);
  EXPECT_NEAR(fit.T_camera_table.translation().y(), 0.0f, 1e-5f);
  // x: the camera's x projected; a right-handed rotation.
  EXPECT_NEAR(fit.T_camera_table.linear().col(0).y(), 0.0f, 1e-5f);
  EXPECT_GT(fit.T_camera_table.linear().col(0).x(), 0.0f);
  EXPECT_NEAR(fit.T_camera_table.linear().determinant(), 1.0f, 1e-5f);
  EXPECT_LT(fit.rms, 0.003f);
}

TEST(TablePlane, EmptySimulatedTableMatchesTheTruth) {
  const sim::Simulator s = ideal_table("empty_table");
  const BopFrame f = s.frame(0);
  const TablePlaneFit fit = fit_table_plane(depth_to_points(f.depth, f.camera));
  expect_matches_truth(fit, f);
  EXPECT_GT(fit.inlier_share, 0.8f);  // the rest is the floor around the table
}

TEST(TablePlane, SeveralFramesPooled) {
  const sim::Simulator s = ideal_table("empty_table");
  std::vector<PointSet> frames;
  for (int i = 0; i < 4; ++i) frames.push_back(depth_to_points(s.frame(i).depth, s.frame(i).camera));
  const BopFrame f = s.frame(0);
  const TablePlaneFit fit = fit_table_plane(frames);
  expect_matches_truth(fit, f);
  EXPECT_GT(fit.inliers, 3 * static_cast<int>(count_finite(frames[0])));
}

TEST(TablePlane, ClutterAndObjectsDoNotPullThePlane) {
  const sim::Simulator s = ideal_table("cluttered_table");
  for (int i : {0, 20}) {
    SCOPED_TRACE("frame " + std::to_string(i));
    const BopFrame f = s.frame(i);
    expect_matches_truth(fit_table_plane(depth_to_points(f.depth, f.camera)), f);
  }
}

TEST(TablePlane, SameSeedSameResult) {
  const sim::Simulator s(sim::load_scenario(sim::resolve_scenario("cluttered_table")));
  const PointSet pts = depth_to_points(s.frame(3).depth, s.frame(3).camera);
  const TablePlaneFit a = fit_table_plane(pts), b = fit_table_plane(pts);
  EXPECT_EQ(a.plane_camera.normal, b.plane_camera.normal);
  EXPECT_EQ(a.plane_camera.d, b.plane_camera.d);
  EXPECT_EQ(a.inliers, b.inliers);
}

TEST(TablePlane, CheckNoticesAMovedCamera) {
  const sim::Simulator s(sim::load_scenario(sim::resolve_scenario("cluttered_table")));
  const BopFrame f0 = s.frame(0);
  const TablePlaneFit stored = fit_table_plane(depth_to_points(f0.depth, f0.camera));
  ASSERT_TRUE(stored.ok) << stored.reason;

  // Unmoved: a later frame, hands and objects elsewhere.
  const BopFrame f = s.frame(40);
  const PointSet pts = depth_to_points(f.depth, f.camera);
  const PlaneCheck same = check_table_plane(pts, stored);
  EXPECT_FALSE(same.moved) << same.reason;
  EXPECT_LT(same.tilt_deg, 0.1f);
  EXPECT_LT(std::abs(same.offset_m), 0.001f);
  EXPECT_LT(std::abs(same.median_offset_m), 0.002f);

  // The camera turned by 2° about its x axis: the points turn the other way in its frame.
  const Pose turn = make_pose(Eigen::AngleAxisf(2.0f * static_cast<float>(M_PI) / 180, Eigen::Vector3f::UnitX()).toRotationMatrix(),
                              Eigen::Vector3f::Zero());
  const PlaneCheck turned = check_table_plane(transformed(pts, turn), stored);
  EXPECT_TRUE(turned.moved);
  EXPECT_NEAR(turned.tilt_deg, 2.0f, 0.2f);
  EXPECT_FALSE(turned.reason.empty());

  // The camera raised by 1 cm.
  const Pose lift = make_pose(Eigen::Matrix3f::Identity(), 0.01f * stored.plane_camera.normal);
  const PlaneCheck lifted = check_table_plane(transformed(pts, lift), stored);
  EXPECT_TRUE(lifted.moved);
  EXPECT_NEAR(lifted.offset_m, 0.01f, 0.001f);
}

TEST(TablePlane, DegenerateInputSaysWhy) {
  PointSet none;
  TablePlaneFit fit = fit_table_plane(none);
  EXPECT_FALSE(fit.ok);
  EXPECT_FALSE(fit.reason.empty());

  PointSet nan;
  nan.points.assign(10000, Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
  fit = fit_table_plane(nan);
  EXPECT_FALSE(fit.ok);
  EXPECT_NE(fit.reason.find("finite"), std::string::npos) << fit.reason;

  PointSet few;
  for (int i = 0; i < 20; ++i) few.points.emplace_back(0.01f * i, 0.02f * (i % 3), 1.0f);
  fit = fit_table_plane(few);
  EXPECT_FALSE(fit.ok);
  EXPECT_FALSE(fit.reason.empty());

  // A ball of random points: no plane holds 30 % of them.
  PointSet cloud;
  std::uint64_t st = 7;
  auto rnd = [&] {
    st = st * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<float>((st >> 40) & 0xFFFFFF) / 16777216.0f - 0.5f;
  };
  for (int i = 0; i < 5000; ++i) cloud.points.emplace_back(rnd(), rnd(), 1.0f + rnd());
  fit = fit_table_plane(cloud);
  EXPECT_FALSE(fit.ok);
  EXPECT_NE(fit.reason.find("largest plane"), std::string::npos) << fit.reason;

  EXPECT_FALSE(fit_table_plane(std::vector<PointSet>{}).ok);
  const PlaneCheck c = check_table_plane(cloud, TablePlaneFit{});
  EXPECT_FALSE(c.moved);
  EXPECT_FALSE(c.reason.empty());
}

#if FLOWPUT_HAVE_PCD
// Real Kinect v1 scenes (mOSD): labels 1–9 are the table, 20+ the objects. The fitted plane's
// inlier band must hold almost all labelled table points and few object points.
TEST(TablePlane, RealScenesAgreeWithTheTableLabels) {
  const auto dir = kData / "mosd";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << dir << " absent: shared/data absent";
  const TablePlaneConfig cfg;
  int scenes = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".pcd") continue;
    SCOPED_TRACE(entry.path().filename().string());
    const PointSet cloud = load_pcd(entry.path().string());
    ASSERT_EQ(cloud.labels.size(), cloud.size());
    const TablePlaneFit fit = fit_table_plane(cloud, cfg);
    ASSERT_TRUE(fit.ok) << fit.reason;
    size_t table = 0, table_in = 0, object = 0, object_in = 0;
    for (size_t i = 0; i < cloud.size(); ++i) {
      if (!cloud.points[i].allFinite()) continue;
      const bool in = std::abs(fit.plane_camera.signed_distance(cloud.points[i])) < cfg.inlier_band;
      const auto l = cloud.labels[i];
      if (l >= 1 && l <= 9) table++, table_in += in;
      if (l >= 20) object++, object_in += in;
    }
    const double table_share = double(table_in) / table, object_share = double(object_in) / object;
    std::cout << entry.path().filename().string() << ": table points in band " << 100 * table_share << " %, object points "
              << 100 * object_share << " %, rms " << fit.rms * 1000 << " mm\n";
    EXPECT_GT(table_share, 0.95);
    EXPECT_LT(object_share, 0.05);
    ++scenes;
  }
  EXPECT_GT(scenes, 0);
}
#endif

}  // namespace
}  // namespace flowput::perception
