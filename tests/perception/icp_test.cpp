#include "perception/icp.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "sim/shapes.hpp"

namespace flowput::perception {
namespace {

// Scene points: the model's own tracking cloud seen from above (normals with z > -0.2), moved by
// a known pose. ICP from a perturbed start must recover that pose.
std::vector<Eigen::Vector3f> visible_points(const ObjectModel& m, const Pose& T_table_object) {
  std::vector<Eigen::Vector3f> pts;
  for (size_t i = 0; i < m.tracking().size(); ++i)
    if (m.tracking().normals[i].z() > -0.2f) pts.push_back(T_table_object * m.tracking().points[i]);
  return pts;
}

TEST(Icp, RecoversAKnownPoseFromAPerturbedStart) {
  const ObjectModel model("relief", sim::relief_map());
  const Pose truth = planar_pose(0.1f, -0.05f, 0, 0.4f);
  const auto scene = visible_points(model, truth);
  const Pose start = planar_pose(0.1f + 0.012f, -0.05f - 0.008f, 0.0f, 0.4f + 0.12f);  // 1.4 cm, 7°
  IcpConfig cfg;
  cfg.cutoffs = {0.05f, 0.02f, 0.01f};
  const IcpResult r = align_icp(scene, model, start, cfg);
  EXPECT_TRUE(r.converged);
  // Noise-free points on the model surface: the pose comes back to well under a millimetre and
  // a tenth of a degree (the 2 mm sampling of the target cloud leaves a small bias).
  EXPECT_LT(translation_distance(r.T_table_object, truth), 0.0005f);
  EXPECT_LT(rotation_distance(r.T_table_object, truth), 0.002f);
  EXPECT_GT(r.inlier_share, 0.99f);
  EXPECT_LT(r.inlier_rms, 0.0015f);
}

TEST(Icp, PlanarModeKeepsTheObjectOnTheTable) {
  const ObjectModel model("car", sim::toy_car());
  const Pose truth = planar_pose(-0.2f, 0.1f, 0, -1.0f);
  const auto scene = visible_points(model, truth);
  IcpConfig cfg;
  cfg.planar = true;
  cfg.cutoffs = {0.03f, 0.01f};
  const IcpResult r = align_icp(scene, model, planar_pose(-0.19f, 0.11f, 0, -0.9f), cfg);
  EXPECT_LT(translation_distance(r.T_table_object, truth), 0.0005f);
  EXPECT_LT(rotation_distance(r.T_table_object, truth), 0.002f);
  // Planar: z and the tilt never change.
  EXPECT_NEAR(r.T_table_object.translation().z(), 0.0f, 1e-6);
  EXPECT_NEAR(r.T_table_object.linear()(2, 2), 1.0f, 1e-6);
}

TEST(Icp, SixDofLeavesWhatTheTopDoesNotConstrainWhereItWas) {
  // A held box seen only by its flat top (its sides hidden by the hands), 6 cm up, a quarter of a
  // metre from the table's origin (carry_in): the top fixes the height and the tilt, nothing fixes
  // x, y and the turn about the vertical. Those must stay at the start, not take a step from the
  // rounding noise of a singular system (it stepped 33 cm in carry_in before
  // IcpConfig::degenerate_ratio).
  const ObjectModel model("box", sim::box(0.1f, 0.06f, 0.03f));
  Pose truth = planar_pose(-0.25f, 0.05f, 0.06f, 0.3f);
  std::vector<Eigen::Vector3f> top;  // 1 cm inside the top's edges, 2 mm apart: no side sample is nearest
  for (float x = -0.04f; x <= 0.04f; x += 0.002f)
    for (float y = -0.02f; y <= 0.02f; y += 0.002f) top.push_back(truth * Eigen::Vector3f(x, y, 0.03f));
  // Start 3 mm low, tilted by 1°, and 4 mm / 2° off in what the top cannot see.
  Pose start = truth * Eigen::AngleAxisf(0.0175f, Eigen::Vector3f::UnitX());
  start.translation() += Eigen::Vector3f(0.004f, -0.004f, -0.003f);
  start.linear() = Eigen::AngleAxisf(0.035f, Eigen::Vector3f::UnitZ()).toRotationMatrix() * start.linear();
  IcpConfig cfg;
  cfg.cutoffs = {0.05f, 0.025f, 0.01f};
  const IcpResult r = align_icp(top, model, start, cfg);
  const Pose& T = r.T_table_object;
  // What the top fixes comes back: its plane (height of the top's centre, normal) to a tenth of a
  // millimetre and a hundredth of a radian (exact points; the 2 mm model sampling leaves a bias).
  const Eigen::Vector3f n_true = truth.linear().col(2), n = T.linear().col(2);
  EXPECT_LT(std::acos(std::min(1.0f, n.dot(n_true))), 0.01f);
  EXPECT_NEAR(n_true.dot(T * Eigen::Vector3f(0, 0, 0.03f) - truth * Eigen::Vector3f(0, 0, 0.03f)), 0.0f, 1e-4f);
  // The rest stays within a millimetre and a degree of the start (a step of the tilt about the
  // box's origin moves its origin sideways by ≈ 3 cm × 1° = 0.5 mm).
  EXPECT_LT((T.translation() - start.translation()).head<2>().norm(), 0.001f) << T.translation().transpose();
  const float yaw = std::atan2(T.linear()(1, 0), T.linear()(0, 0)), yaw0 = std::atan2(start.linear()(1, 0), start.linear()(0, 0));
  EXPECT_LT(std::abs(yaw - yaw0), 0.0175f);
  EXPECT_GT(r.inlier_share, 0.99f);
}

TEST(Icp, OutliersBeyondTheCutoffDoNotPullThePose) {
  const ObjectModel model("box", sim::box(0.1f, 0.06f, 0.03f));
  const Pose truth = planar_pose(0, 0, 0, 0.2f);
  auto scene = visible_points(model, truth);
  // A "hand": a dense blob 4 cm above the box, as many points as the box has.
  const size_t n = scene.size();
  for (size_t i = 0; i < n; ++i)
    scene.emplace_back(0.02f + 0.01f * std::sin(i * 0.37f), 0.01f * std::cos(i * 0.51f), 0.07f + 0.005f * std::sin(i * 0.13f));
  IcpConfig cfg;
  cfg.cutoffs = {0.025f};
  const IcpResult r = align_icp(scene, model, planar_pose(0.005f, 0.004f, 0, 0.25f), cfg);
  EXPECT_LT(translation_distance(r.T_table_object, truth), 0.001f);
  EXPECT_NEAR(r.inlier_share, 0.5f, 0.02f);  // the blob is all outliers
}

TEST(Icp, GridCorrespondencesFindThePoseTheExactNearestSampleFinds) {
  // IcpConfig::grid_correspondences (tracking's ICP): the grid cell's sample instead of the walk to
  // the nearest one. Noisy points (1.5 mm along z, Kinect v2 at 1 m), a perturbed start, planar and
  // 6 DoF, two shapes with many edges: both ways must land on the truth, and on each other well
  // within the noise's effect on the pose (the two differ only for points within a cell of an
  // edge, where the cell's sample can be another face's).
  for (const bool planar : {true, false}) {
    for (const char* shape : {"relief", "car"}) {
      SCOPED_TRACE(std::string(shape) + (planar ? " planar" : " 6 DoF"));
      const ObjectModel model(shape, std::string(shape) == "relief" ? sim::relief_map() : sim::toy_car());
      const Pose truth = planar_pose(0.1f, -0.05f, 0, 0.4f);
      auto scene = visible_points(model, truth);
      for (size_t i = 0; i < scene.size(); ++i) scene[i].z() += 0.0015f * std::sin(static_cast<float>(i) * 12.9898f) * 1.41f;
      const Pose start = planar_pose(0.1f + 0.008f, -0.05f - 0.006f, 0.0f, 0.4f + 0.07f);  // 1 cm, 4°
      IcpConfig cfg;
      cfg.planar = planar;
      cfg.cutoffs = {0.05f, 0.025f, 0.01f};
      const IcpResult exact = align_icp(scene, model, start, cfg);
      cfg.grid_correspondences = true;
      const IcpResult grid = align_icp(scene, model, start, cfg);
      // Both on the truth within half a millimetre and 0.2° (≈ 2000 points of 1.5 mm noise move
      // the pose by hundredths of a millimetre; the rest is the 2 mm sampling's bias).
      EXPECT_LT(translation_distance(exact.T_table_object, truth), 0.0005f);
      EXPECT_LT(translation_distance(grid.T_table_object, truth), 0.0005f);
      EXPECT_LT(rotation_distance(grid.T_table_object, truth), 0.0035f);
      // And on each other within a fifth of a millimetre and 0.1°.
      EXPECT_LT(translation_distance(grid.T_table_object, exact.T_table_object), 0.0002f);
      EXPECT_LT(rotation_distance(grid.T_table_object, exact.T_table_object), 0.00175f);
      // The final statistics walk to the nearest sample in both: the same within noise.
      EXPECT_NEAR(grid.inlier_share, exact.inlier_share, 0.01f);
      EXPECT_NEAR(grid.inlier_rms, exact.inlier_rms, 0.0001f);
    }
  }
}

TEST(Icp, TooFewPointsLeavesThePoseAndSaysSo) {
  const ObjectModel model("box", sim::box(0.05f, 0.05f, 0.02f));
  const Pose start = planar_pose(0.1f, 0, 0, 0);
  const IcpResult r = align_icp({}, model, start);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.inliers, 0);
  EXPECT_TRUE(r.T_table_object.isApprox(start));
}

}  // namespace
}  // namespace flowput::perception
