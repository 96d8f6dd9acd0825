// The live calibration loop on the virtual hardware, against the simulator's truth: the flash test
// measures the rig's latency, the pair check retakes frames that still show the previous pattern,
// a whole live calibration (latency jitter, dropped frames, auto-exposure switched off by the
// loop, projector warm-up) recovers the true projector, and a camera lost mid-run ends it with the
// views captured so far.
#include "calibration/live_calibration.hpp"
#include "core/angles.hpp"

#include <gtest/gtest.h>

#include <cstdlib>

#include "calibration/sim_capture.hpp"
#include "calibration/virtual_rig.hpp"
#include "calibration/window_display.hpp"
#include "core/error.hpp"
#include "sensor/fault_source.hpp"
#include "sim/scenario.hpp"

namespace flowput::calibration {
namespace {


sim::Scenario calib_boxes() { return sim::load_scenario(sim::resolve_scenario("calib_boxes")); }

VirtualRigConfig quiet_rig(int latency, std::uint64_t seed) { return VirtualRigConfig::ideal(latency, seed); }

TEST(LiveCalibration, FlashTestMeasuresTheRigsLatency) {
  for (int latency : {1, 3, 5}) {
    VirtualRig rig(calib_boxes(), quiet_rig(latency, 10 + latency));
    FrameClock clock(rig.camera());
    const LatencyResult r = measure_latency(clock, rig.display());
    // Without jitter or blended frames every switch is seen exactly `latency` frames after it.
    EXPECT_EQ(r.latency_frames, latency);
    for (int m : r.measured) EXPECT_EQ(m, latency);
    EXPECT_GT(r.lit_share, 0.3f) << "calib_boxes: the projector lights about 60 % of the camera";
    EXPECT_GT(r.white_level, r.black_level + 25);
  }
}

TEST(LiveCalibration, FlashTestWithJitterAndDropsStaysInTheRigsRange) {
  VirtualRigConfig c;  // latency 1-5 with jitter, blended frames, 3 % drops
  for (std::uint64_t seed : {3u, 4u}) {
    c.seed = seed;
    VirtualRig rig(calib_boxes(), c);
    FrameClock clock(rig.camera());
    const LatencyResult r = measure_latency(clock, rig.display());
    // A blended frame can reach 90 % of the step one frame early; a drop can only delay the
    // first frame seen (numbers come from timestamps, so it does not shift the count).
    EXPECT_GE(r.latency_frames, c.latency_min_frames - 1);
    EXPECT_LE(r.latency_frames, c.latency_max_frames + 1);
  }
}

TEST(LiveCalibration, StaleFramesAreRetakenUntilThePatternsDecodeAsTheSimulatorsOwn) {
  // The loop is told a latency of 1 frame while the projector takes 4: the first frames after each
  // switch still show the previous pattern. The pair check must catch every such pair.
  VirtualRig rig(calib_boxes(), quiet_rig(4, 7));
  FrameClock clock(rig.camera());
  const auto patterns = gray_code_sequence(1280, 800);
  const SequenceCapture s = capture_sequence(clock, rig.display(), patterns, true, 1);
  EXPECT_GT(s.retakes, 0);
  EXPECT_GE(s.latency_frames, 4) << "retakes add a frame of latency each until the pairs agree";
  // Reference: the same scene captured frame-exactly by the simulator (other noise).
  sim::Simulator ref(calib_boxes());
  const PatternCapture exact = capture_sim(ref, patterns, 1000);
  const DecodedImage a = decode_gray_code(s.capture.images, 1280, 800), b = decode_gray_code(exact.images, 1280, 800);
  int both = 0, same = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x)
      if (a.decoded(x, y) && b.decoded(x, y)) {
        ++both;
        same += std::abs(a.u.at(x, y) - b.u.at(x, y)) <= 1 && std::abs(a.v.at(x, y) - b.v.at(x, y)) <= 1;
      }
  ASSERT_GT(both, 10000);
  // Noise flips a bit at a stripe edge now and then (±1 px is the decode's quantisation); a stale
  // pattern left in would put whole stripes (half the pixels of a bit) elsewhere.
  EXPECT_GT(static_cast<double>(same) / both, 0.98) << same << " of " << both;
}

TEST(LiveCalibration, OnVirtualHardwareRecoversTheTrueProjector) {
  VirtualRigConfig c;  // everything real hardware does: latency 1-5 with jitter, drops, auto-exposure, warm-up
  c.seed = 21;
  VirtualRig rig(calib_boxes(), c);
  LivePrompt prompt;
  std::vector<int> waits;
  prompt.wait = [&](int view) {
    waits.push_back(view);
    if (view < 0) rig.clear_table();
    else rig.move_targets(view);
  };
  LiveCalibrationConfig cfg;
  cfg.views = 2;
  const LiveCalibrationResult live = run_live_calibration(rig.camera(), rig.display(), prompt, cfg, [&](bool on) {
    rig.set_auto_exposure(on);
    return true;
  });
  ASSERT_TRUE(live.captured) << live.error;
  EXPECT_FALSE(rig.auto_exposure()) << "the loop switches the camera's auto-exposure off first";
  EXPECT_EQ(waits, (std::vector<int>{0, 1, -1}));
  EXPECT_GT(live.camera_gaps, 0) << "the rig drops 3 % of the frames: the run must have met some";
  ASSERT_TRUE(live.result.ok);
  const Calibration& cal = live.result.calibration;
  const float dt = translation_distance(cal.T_table_projector, rig.true_T_table_projector());
  const float dr = rotation_distance(cal.T_table_projector, rig.true_T_table_projector()) / kDeg;
  std::printf("latency %d frames, retakes %d + %d, gaps %d; median %.3f px; pose %.2f mm %.3f deg; fx %.2f (true %.2f)\n",
              live.latency.latency_frames, live.views[0].retakes, live.views[1].retakes, live.camera_gaps, live.result.median_px,
              1000 * dt, dr, cal.projector.fx, rig.true_projector().fx);
  // The targets for a live calibration: 0.5 px, 2 mm, 0.2°. The frame-exact capture
  // reaches 0.07 px, 0.2 mm, 0.005° (calibrate_test); the warm-up moves the image by < 0.1 px
  // during the run, which is the difference allowed for here.
  EXPECT_LE(live.result.median_px, 0.5);
  EXPECT_LE(dt, 0.002f);
  EXPECT_LE(dr, 0.2f);
  // Where it matters: projector pixels of table points under the projector, calibrated vs true.
  double worst = 0;
  const CameraModel& tp = rig.true_projector();
  for (float x = -0.4f; x <= 0.4f; x += 0.1f)
    for (float y = -0.25f; y <= 0.25f; y += 0.1f) {
      const Eigen::Vector3f p(x, y, 0);
      const auto a = tp.project((rig.true_T_table_projector().inverse() * p).cast<double>());
      const auto b = cal.projector.project((cal.T_table_projector.inverse() * p).cast<double>());
      ASSERT_TRUE(a && b);
      worst = std::max(worst, (*a - *b).norm());
    }
  EXPECT_LE(worst, 0.5) << "projector pixels on the table";
  // The empty-table capture sees the table where the simulator has it (1 mm: depth noise of
  // a 30-frame mean, well below the 2 mm that the objects would add at their lowest).
  ASSERT_EQ(live.empty_table.size(), 30u);
  const DepthImage mean = mean_depth(live.empty_table);
  const CameraModel& cam = live.empty_table[0].camera;
  const Pose T_table_camera = rig.simulator().T_table_camera();
  int on_table = 0, off = 0;
  for (int v = 0; v < mean.height; v += 8)
    for (int u = 0; u < mean.width; u += 8) {
      const float z = mean.at(u, v);
      if (z <= 0) continue;
      const Eigen::Vector3f p = T_table_camera * cam.unproject(u, v, z).cast<float>();
      if (std::abs(p.x()) < 0.7f && std::abs(p.y()) < 0.4f) (std::abs(p.z()) < 0.003f ? on_table : off)++;
    }
  EXPECT_GT(on_table, 500);
  EXPECT_EQ(off, 0) << "something stands on the cleared table";
}

TEST(LiveCalibration, CameraLostMidRunEndsWithTheViewsCaptured) {
  VirtualRigConfig c = quiet_rig(2, 5);
  VirtualRig rig(calib_boxes(), c);
  // At a latency of 2 frames without jitter or drops every pattern takes 2 frames: the flash test
  // 38 (15 + 15 + 4 x 2), a view 88; view 2 runs from frame 126 to 214. Lost from frame 170 on.
  sensor::FaultSource camera(std::make_unique<sensor::BorrowedSource>(rig.camera()), sensor::FaultPlan{{{170, 100000}}, {}});
  LivePrompt prompt;
  prompt.wait = [&](int view) { rig.move_targets(std::max(view, 0)); };
  LiveCalibrationConfig cfg;
  cfg.views = 2;
  const LiveCalibrationResult live = run_live_calibration(camera, rig.display(), prompt, cfg);
  EXPECT_FALSE(live.captured);
  EXPECT_NE(live.error.find("lost"), std::string::npos) << live.error;
  EXPECT_NE(live.error.find("frame 170"), std::string::npos) << live.error;
  ASSERT_EQ(live.views.size(), 1u) << "the first view was complete before the camera went";
  EXPECT_EQ(live.views[0].capture.images.size(), 44u);
  EXPECT_EQ(live.camera_frames, 170);
}

TEST(WindowDisplay, NoDisplayIsAnErrorNamingTheFlag) {
  const char* d = std::getenv("DISPLAY");
  const char* wl = std::getenv("WAYLAND_DISPLAY");
  const std::string saved_d = d ? d : "", saved_wl = wl ? wl : "";
  unsetenv("DISPLAY");
  unsetenv("WAYLAND_DISPLAY");
  try {
    WindowDisplay w("HDMI-9");
    ADD_FAILURE() << "a window opened without a display";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "--projector window:HDMI-9");
  }
  if (d) setenv("DISPLAY", saved_d.c_str(), 1);
  if (wl) setenv("WAYLAND_DISPLAY", saved_wl.c_str(), 1);
}

TEST(TextImage, TextIsBrightAndCentred) {
  const ColorImage img = text_image(1280, 800, {"Move the targets", "then press Enter"});
  int bright = 0, bright_outside = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      if (img.at(x, y).r > 200) (y > 300 && y < 500 && x > 200 && x < 1080 ? bright : bright_outside)++;
  EXPECT_GT(bright, 2000);
  EXPECT_EQ(bright_outside, 0);
}

}  // namespace
}  // namespace flowput::calibration
