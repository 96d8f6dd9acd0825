#include "calibration/calibrate.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "calibration/check.hpp"
#include "calibration/sim_capture.hpp"
#include "core/angles.hpp"
#include "sim/scenario.hpp"

namespace flowput::calibration {
namespace {


struct SimRun {
  std::unique_ptr<sim::Simulator> sim;
  CalibrationResult result;
};

// The true projector's lens in the calibrated set-ups (OpenCV's k1 k2 p1 p2 k3; the solver
// estimates k1 and k2): ≈ 5 px of distortion at the image corner, like a short-throw lens.
const std::string kLens = "projector.distortion=[0.08, -0.02, 0, 0, 0]";

// Captures the full Gray-code sequence of a scenario (44 simulated frames) and calibrates.
SimRun simulate(const std::string& scenario, const std::vector<std::string>& overrides = {}) {
  SimRun r;
  r.sim = std::make_unique<sim::Simulator>(sim::load_scenario(sim::resolve_scenario(scenario), overrides));
  const std::vector<PatternCapture> views{capture_sim(*r.sim, gray_code_sequence(1280, 800))};
  r.result = calibrate(views, r.sim->T_table_camera());
  for (const auto& d : r.result.diagnoses) std::printf("  [%s] %s: %s\n", scenario.c_str(), d.name.c_str(), d.what.c_str());
  return r;
}

// The good scene is calibrated once for the tests that need it.
class CalibrateSim : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { good_ = new SimRun(simulate("calib_boxes", {kLens})); }
  static void TearDownTestSuite() {
    delete good_;
    good_ = nullptr;
  }
  static SimRun* good_;
};
SimRun* CalibrateSim::good_ = nullptr;

TEST_F(CalibrateSim, RecoversTheSimulatedProjector) {
  const CalibrationResult& r = good_->result;
  ASSERT_TRUE(r.ok);
  const CameraModel& p = r.calibration.projector;
  const CameraModel& t = good_->sim->projector_camera();
  const float dt = translation_distance(r.calibration.T_table_projector, good_->sim->T_table_projector());
  const float dr = rotation_distance(r.calibration.T_table_projector, good_->sim->T_table_projector()) / kDeg;
  std::printf("median %.3f px p95 %.3f px coverage %.2f; fx %.2f (true %.2f) cx %.2f cy %.2f; pose %.2f mm %.3f deg\n", r.median_px,
              r.p95_px, r.coverage, p.fx, t.fx, p.cx, p.cy, dt * 1000, dr);
  // The targets are 0.5 px, 2 mm and 0.2°; what the calibration does is far better
  // (docs/BENCHMARKS.md, two views over 5 seeds: median 0.065 px, worst 0.066 px; position worst
  // 0.23 mm; rotation worst 0.010°). One view here: held to those figures plus a margin for the
  // single view (median 0.1 px, 1 mm, 0.05°), so that a regression shows.
  EXPECT_LE(r.median_px, 0.1);
  EXPECT_LE(dt, 0.001f);
  EXPECT_LE(dr, 0.05f);
  // Intrinsics: focal length within 0.1 % (2.6 px; 1 mm of pose along the axis is 0.04 %),
  // principal point within 2 px.
  EXPECT_NEAR(p.fx, t.fx, 0.001 * t.fx);
  EXPECT_NEAR(p.fy, t.fy, 0.001 * t.fy);
  EXPECT_NEAR(p.cx, t.cx, 2.0);
  EXPECT_NEAR(p.cy, t.cy, 2.0);
  // The lens: the true projector's is distorted (kLens: k1 0.08, k2 -0.02, ≈ 5 px at the image
  // corner), and the solved model must send every ray where the true one does. Held to the
  // issue's 0.5 px target, the reprojection claim, over a grid across the whole image, corners
  // included (the least constrained place; the reprojection median is 0.07 px): an error there
  // from a missing or wrong lens is several pixels (checked below on the truth itself).
  double worst_px = 0, pinhole_px = 0;
  for (double fu = 0; fu <= 1.0; fu += 0.125)
    for (double fv = 0; fv <= 1.0; fv += 0.125) {
      const Eigen::Vector2d xn(((fu - 0.5) * t.width) / t.fx, ((fv - 0.5) * t.height) / t.fy);  // a pinhole ray across the image
      worst_px = std::max(worst_px, (p.distort_normalized(xn) - t.distort_normalized(xn)).norm());
      CameraModel pinhole = t;
      pinhole.distortion = {};
      pinhole_px = std::max(pinhole_px, (pinhole.distort_normalized(xn) - t.distort_normalized(xn)).norm());
    }
  std::printf("lens: solved within %.2f px of the truth over the image (a pinhole: %.2f px); k1 %.4f (true %.4f) k2 %.4f (true %.4f)\n",
              worst_px, pinhole_px, p.distortion.k1, t.distortion.k1, p.distortion.k2, t.distortion.k2);
  ASSERT_GT(pinhole_px, 3.0) << "the true lens must be distorted enough for this check to mean something";
  EXPECT_LT(worst_px, 0.5);
  // k1 itself within 10 % (measured 1 %); k2 is not held: it trades off against k1 and the focal
  // length at the image's edge, where the pixels above are what counts.
  EXPECT_NEAR(p.distortion.k1, t.distortion.k1, 0.1 * std::abs(t.distortion.k1));
  // The good scene raises no diagnosis.
  EXPECT_TRUE(r.diagnoses.empty());
  EXPECT_GT(r.coverage, 0.9f);
}

TEST_F(CalibrateSim, CheckSeesNothingMovedOnTheSameSetup) {
  ASSERT_TRUE(good_->result.ok);
  // The same set-up, other noise (another seed): nothing moved.
  sim::Simulator s(sim::load_scenario(sim::resolve_scenario("calib_boxes"), {"seed=7", kLens}));
  const CheckResult c = check_calibration(good_->result.calibration, capture_sim(s, check_sequence(1280, 800, 6)));
  ASSERT_TRUE(c.ok) << c.reason;
  std::printf("unmoved: median %.3f px, shift %.2f mm, %.3f deg\n", c.median_px, 1000 * c.projector_shift_m, c.projector_rotation_deg);
  EXPECT_FALSE(c.camera_moved);
  EXPECT_FALSE(c.projector_moved) << c.summary;
  EXPECT_LT(c.median_px, 0.5);
}

TEST_F(CalibrateSim, CheckSeesTheProjectorMovedByOneCentimetre) {
  ASSERT_TRUE(good_->result.ok);
  sim::Simulator s(sim::load_scenario(sim::resolve_scenario("calib_boxes"), {"projector.position=[0.01, -0.10, 2.35]", "projector.look_at=[0.01, 0, 0]", kLens}));
  const CheckResult c = check_calibration(good_->result.calibration, capture_sim(s, check_sequence(1280, 800, 6)));
  ASSERT_TRUE(c.ok) << c.reason;
  std::printf("moved 1 cm: median %.3f px, shift %.2f mm, %.3f deg\n", c.median_px, 1000 * c.projector_shift_m, c.projector_rotation_deg);
  EXPECT_FALSE(c.camera_moved);
  EXPECT_TRUE(c.projector_moved);
  // Shifted 1 cm sideways without turning: the re-solved pose must say so within 1 mm (the
  // calibration's own error is ≈ 0.5 mm). (Moved but re-aimed at the table's centre, the image on
  // the table shifts only ≈ 0.3 px; the re-solved pose still shows 10 mm and 0.25°.)
  const Pose T_true = s.T_table_camera().inverse() * s.T_table_projector();
  EXPECT_NEAR(c.projector_shift_m, translation_distance(T_true, good_->result.calibration.T_camera_projector()), 0.001);
  EXPECT_GT(c.median_px, 5.0);  // 1 cm at 2.35 m ≈ 11 projector pixels
}

TEST(CalibrateDiagnosis, FlatSceneIsTooFlat) {
  const SimRun r = simulate("empty_table");
  EXPECT_TRUE(has(r.result.diagnoses, "SCENE_TOO_FLAT"));
  EXPECT_FALSE(r.result.ok);  // fatal: no intrinsics from one plane
  EXPECT_FALSE(has(r.result.diagnoses, "PATTERNS_TOO_DARK"));
}

TEST(CalibrateDiagnosis, DimProjectorIsTooDark) {
  const SimRun r = simulate("calib_boxes", {"projector.brightness=0.05"});
  EXPECT_TRUE(has(r.result.diagnoses, "PATTERNS_TOO_DARK"));
  EXPECT_FALSE(has(r.result.diagnoses, "PATTERNS_WASHED_OUT"));
}

TEST(CalibrateDiagnosis, BrightProjectorIsWashedOut) {
  const SimRun r = simulate("calib_boxes", {"projector.brightness=2.0"});
  EXPECT_TRUE(has(r.result.diagnoses, "PATTERNS_WASHED_OUT"));
  EXPECT_FALSE(has(r.result.diagnoses, "PATTERNS_TOO_DARK"));
}

TEST(CalibrateDiagnosis, ProjectorMostlyOffTheTableHasLowCoverage) {
  // Aimed 1 m to the east: most of its image lands beyond the camera's view.
  const SimRun r = simulate("calib_boxes", {"projector.position=[1.0, -0.10, 2.35]", "projector.look_at=[1.0, 0, 0]"});
  EXPECT_TRUE(has(r.result.diagnoses, "LOW_COVERAGE"));
  EXPECT_LT(r.result.coverage, 0.5f);
}

}  // namespace
}  // namespace flowput::calibration
