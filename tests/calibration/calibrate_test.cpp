#include "calibration/calibrate.hpp"

#include <gtest/gtest.h>

#include <cstdio>

#include "calibration/sim_capture.hpp"
#include "sim/scenario.hpp"

namespace flowput::calibration {
namespace {

constexpr float kRad2Deg = 180.0f / static_cast<float>(M_PI);

[[maybe_unused]] PatternCapture capture(const std::string& scenario, const std::vector<std::string>& overrides = {}) {
  sim::Simulator s(sim::load_scenario(sim::resolve_scenario(scenario), overrides));
  return capture_sim(s, gray_code_sequence(1280, 800));
}

TEST(Calibrate, RecoversTheSimulatedProjector) {
  sim::Simulator s(sim::load_scenario(sim::resolve_scenario("calib_boxes")));
  std::vector<PatternCapture> views{capture_sim(s, gray_code_sequence(1280, 800))};
  const CalibrationResult r = calibrate(views, s.T_table_camera());
  for (const auto& d : r.diagnoses) std::printf("%s: %s\n", d.name.c_str(), d.what.c_str());
  ASSERT_TRUE(r.ok);
  const CameraModel& p = r.calibration.projector;
  const CameraModel& t = s.projector_camera();
  std::printf("points %zu inliers %d median %.3f p95 %.3f coverage %.2f offplane %.2f\n", r.correspondences.size(),
              r.solution.inliers, r.median_px, r.p95_px, r.coverage, r.off_plane_share);
  std::printf("fx %.2f/%.2f fy %.2f/%.2f cx %.2f/%.2f cy %.2f/%.2f k1 %.4f k2 %.4f sigma_fx %.2f\n", p.fx, t.fx, p.fy, t.fy, p.cx, t.cx, p.cy, t.cy,
              p.distortion.k1, p.distortion.k2, r.solution.fx_sigma_px);
  const float dt = translation_distance(r.calibration.T_table_projector, s.T_table_projector());
  const float dr = rotation_distance(r.calibration.T_table_projector, s.T_table_projector()) * kRad2Deg;
  std::printf("pose error %.2f mm %.3f deg; decode %.2fs solve %.2fs\n", dt * 1000, dr, r.seconds_decode, r.seconds_solve);
  EXPECT_LE(r.median_px, 0.5);
  EXPECT_LE(dt, 0.002f);
  EXPECT_LE(dr, 0.2f);
}

}  // namespace
}  // namespace flowput::calibration
namespace flowput::calibration {
namespace {
TEST(Calibrate, Experiment) {
  for (int noise = 0; noise < 2; ++noise) {
    std::vector<std::string> ov;
    if (noise == 0) ov.push_back("camera={noise: {enabled: false}}");
    sim::Simulator s(sim::load_scenario(sim::resolve_scenario("calib_boxes"), ov));
    std::vector<PatternCapture> v{capture_sim(s, gray_code_sequence(1280, 800))};
    CalibrationConfig cfg;
    const CalibrationResult r = calibrate(v, s.T_table_camera(), cfg);
    const CameraModel& p = r.calibration.projector;
    const Pose dT = s.T_table_projector().inverse() * r.calibration.T_table_projector;
    double zs[4] = {0, 0, 0, 0};
    int ns[4] = {0, 0, 0, 0};
    for (const auto& c : r.correspondences) {
      const float z = (s.T_table_camera() * c.p_camera.cast<float>()).z();
      for (int k = 0; k < 4; ++k)
        if (std::abs(z - 0.1f * k) < 0.01f) zs[k] += z - 0.1 * k, ++ns[k];
    }
    std::printf("noise %d: median %.3f fx %.2f err %.2f mm (%.2f %.2f %.2f); z bias mm %.3f %.3f %.3f %.3f\n", noise, r.median_px, p.fx,
                dT.translation().norm() * 1000, dT.translation().x() * 1000, dT.translation().y() * 1000, dT.translation().z() * 1000,
                1000 * zs[0] / ns[0], 1000 * zs[1] / ns[1], 1000 * zs[2] / ns[2], 1000 * zs[3] / ns[3]);
  }
}
}  // namespace
}  // namespace flowput::calibration
