#include "perception/track_eval.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace flowput::perception {
namespace {

std::vector<GtPose> straight_line(int frames) {
  std::vector<GtPose> gt;
  for (int f = 0; f < frames; ++f) gt.push_back({f, "car", planar_pose(0.01f * f, 0, 0, 0), 1.0f});
  return gt;
}

TEST(TrackEval, PerfectTrackingSucceedsWithZeroError) {
  const auto gt = straight_line(20);
  std::vector<EstimatedPose> est;
  for (const auto& g : gt) est.push_back({g.frame, "car", 1, g.T_table_object, true});
  const auto r = evaluate_tracking(gt, est);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_TRUE(r[0].success);
  EXPECT_EQ(r[0].latency_frames(), 0);
  EXPECT_EQ(r[0].frames_counted, 20);
  EXPECT_FLOAT_EQ(r[0].translation_max, 0);
}

TEST(TrackEval, LatencyCountsFramesBeforeRecognition) {
  const auto gt = straight_line(20);
  std::vector<EstimatedPose> est;
  for (const auto& g : gt)
    if (g.frame >= 4) est.push_back({g.frame, "car", 1, g.T_table_object, true});
  const auto r = evaluate_tracking(gt, est);
  EXPECT_EQ(r[0].latency_frames(), 4);
  EXPECT_TRUE(r[0].success);  // never lost after it was recognised
}

TEST(TrackEval, OneFrameOffByMoreThan3mmOrALostFrameFails) {
  const auto gt = straight_line(20);
  std::vector<EstimatedPose> est;
  for (const auto& g : gt) {
    Pose p = g.T_table_object;
    if (g.frame == 10) p.translation().y() += 0.0035f;  // 3.5 mm along y: beyond the criterion
    est.push_back({g.frame, "car", 1, p, true});
  }
  auto r = evaluate_tracking(gt, est);
  EXPECT_FALSE(r[0].success);
  EXPECT_EQ(r[0].frames_within, 19);
  EXPECT_NEAR(r[0].translation_max, 0.0035f, 1e-6);
  // 2.9 mm along each of two axes (4.1 mm in all) is still within "3 mm along any axis".
  est[10].T_table_object = planar_pose(0.1f + 0.0029f, 0.0029f, 0, 0);
  r = evaluate_tracking(gt, est);
  EXPECT_TRUE(r[0].success);
  // 6° of yaw is not.
  est[10].T_table_object = planar_pose(0.1f, 0, 0, 6.0f * static_cast<float>(M_PI) / 180);
  EXPECT_FALSE(evaluate_tracking(gt, est)[0].success);
  // A lost frame is a failure too.
  est.erase(est.begin() + 10);
  r = evaluate_tracking(gt, est);
  EXPECT_FALSE(r[0].success);
  EXPECT_EQ(r[0].frames_lost, 1);
}

TEST(TrackEval, CopiesOfOneModelAreMatchedByPosition) {
  std::vector<GtPose> gt;
  std::vector<EstimatedPose> est;
  for (int f = 0; f < 5; ++f) {
    gt.push_back({f, "piece", planar_pose(0.0f, 0, 0, 0), 1});
    gt.push_back({f, "piece", planar_pose(0.2f, 0, 0, 0), 1});
    // Reported in the other order, and the second copy 1 cm off.
    est.push_back({f, "piece", 2, planar_pose(0.21f, 0, 0, 0), true});
    est.push_back({f, "piece", 1, planar_pose(0.0f, 0, 0, 0), true});
  }
  const auto r = evaluate_tracking(gt, est);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_TRUE(r[0].success);
  EXPECT_EQ(r[1].recognised_frame, -1);  // 1 cm off is never within the criterion
  EXPECT_FALSE(r[1].success);
}

TEST(TrackEval, HiddenFramesDoNotCount) {
  auto gt = straight_line(10);
  for (auto& g : gt)
    if (g.frame >= 3 && g.frame < 6) g.visible_share = 0.1f;
  std::vector<EstimatedPose> est;
  for (const auto& g : gt)
    if (g.visible_share > 0.5f) est.push_back({g.frame, "car", 1, g.T_table_object, true});
  const auto r = evaluate_tracking(gt, est);
  EXPECT_TRUE(r[0].success);
  EXPECT_EQ(r[0].frames_counted, 7);
}


// The object turned by `angle` about the vertical axis through (ax, ay) of its own frame: what a
// symmetric model's copy of the truth is. Written here from Eigen directly, not with the code
// under test.
Pose turned(const Pose& T, float ax, float ay, float angle_deg) {
  const Eigen::Translation3f to(ax, ay, 0), back(-ax, -ay, 0);
  const Eigen::AngleAxisf turn(angle_deg * static_cast<float>(M_PI) / 180, Eigen::Vector3f::UnitZ());
  return T * Pose(to * turn * back);
}

// A square box's truth on a slide, its symmetry axis 1 cm off its frame's origin: a quarter turn
// about that axis moves the origin by 1.5 cm, so the axis point must be used, not the origin.
std::vector<GtPose> square_slide(int frames) {
  std::vector<GtPose> gt;
  for (int f = 0; f < frames; ++f) gt.push_back({f, "box", planar_pose(0.2f + 0.004f * f, 0.1f, 0, 0.3f + 0.01f * f), 1.0f});
  return gt;
}

TEST(TrackEval, AQuarterTurnOfASquareBoxIsNoErrorButOfARectangularOneIs) {
  const auto gt = square_slide(12);
  std::vector<EstimatedPose> est;
  for (const auto& g : gt) est.push_back({g.frame, "box", 1, turned(g.T_table_object, 0.01f, -0.004f, 90.0f), true});
  TrackEvalCriteria c;
  EXPECT_FALSE(evaluate_tracking(gt, est, c)[0].success);  // no symmetry given: 90° off
  c.symmetry["box"] = {4, Eigen::Vector2f(0.01f, -0.004f)};
  auto r = evaluate_tracking(gt, est, c)[0];
  EXPECT_TRUE(r.success);
  // The copy is the estimate itself: the residual is float rounding of 12 cm poses (< 1 µm, 0.001°).
  EXPECT_LT(r.translation_max, 1e-6f);
  EXPECT_LT(r.rotation_max, 2e-5f);
  c.symmetry["box"].order = 2;  // a rectangle's half-turn symmetry does not excuse a quarter turn
  EXPECT_FALSE(evaluate_tracking(gt, est, c)[0].success);
  // The same quarter turn about the frame's origin instead of the axis: the origin is where the
  // turn about the axis puts it, plus |R a − a| = 1.5 cm off: a position error, not excused.
  c.symmetry["box"].order = 4;
  for (size_t i = 0; i < est.size(); ++i) est[i].T_table_object = turned(gt[i].T_table_object, 0, 0, 90.0f);
  r = evaluate_tracking(gt, est, c)[0];
  EXPECT_FALSE(r.success);
}

TEST(TrackEval, TheErrorIsMeasuredToTheNearestCopy) {
  // A half-turn plus 3° on a two-fold model: 3° off its nearest copy (within 5°); plus 7°: 7° off
  // (not within). rotation_max is that residual, not the 183° to the truth as given. (The first
  // two frames are exact half-turns, so that the object counts as recognised: frames before
  // recognition are not scored.)
  const auto gt = square_slide(6);
  TrackEvalCriteria c;
  c.symmetry["box"] = {2, Eigen::Vector2f(0.01f, -0.004f)};
  for (const float extra : {3.0f, 7.0f}) {
    std::vector<EstimatedPose> est;
    for (const auto& g : gt)
      est.push_back({g.frame, "box", 1, turned(g.T_table_object, 0.01f, -0.004f, 180.0f + (g.frame >= 2 ? extra : 0.0f)), true});
    const auto r = evaluate_tracking(gt, est, c)[0];
    EXPECT_NEAR(r.rotation_max * 180 / M_PI, extra, 1e-3) << extra;
    EXPECT_EQ(r.success, extra < 5.0f) << extra;
  }
}

TEST(TrackEval, AnyYawOfARoundModelIsNoErrorButATiltIs) {
  const auto gt = square_slide(6);
  TrackEvalCriteria c;
  c.symmetry["box"] = {0, Eigen::Vector2f(0.005f, 0.005f)};
  std::vector<EstimatedPose> est;
  for (const auto& g : gt) est.push_back({g.frame, "box", 1, turned(g.T_table_object, 0.005f, 0.005f, 37.0f + 11.0f * g.frame), true});
  EXPECT_TRUE(evaluate_tracking(gt, est, c)[0].success);
  // 6° of tilt about the object's x axis on top of the turn, from frame 2 on: no yaw explains it.
  for (auto& e : est)
    if (e.frame >= 2) e.T_table_object = e.T_table_object * Pose(Eigen::AngleAxisf(6.0f * static_cast<float>(M_PI) / 180, Eigen::Vector3f::UnitX()));
  const auto r = evaluate_tracking(gt, est, c)[0];
  EXPECT_FALSE(r.success);
  EXPECT_NEAR(r.rotation_max * 180 / M_PI, 6.0, 1e-2);
}

TEST(TrackEval, NearestSymmetricPoseKeepsTheTruthWithoutSymmetryAndRejectsANegativeOrder) {
  const Pose truth = planar_pose(0.1f, 0.2f, 0, 0.5f);
  const Pose est = turned(truth, 0, 0, 90.0f);
  EXPECT_TRUE(nearest_symmetric_pose(est, truth, {1, Eigen::Vector2f::Zero()}).isApprox(truth));
  EXPECT_THROW(nearest_symmetric_pose(est, truth, {-2, Eigen::Vector2f::Zero()}), std::invalid_argument);
}

}  // namespace
}  // namespace flowput::perception
