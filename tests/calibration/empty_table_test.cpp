// The table model from the live calibration's empty-table capture, on the virtual hardware with
// the real_desk noise preset (a unit's fixed bias field, a sagging table of boards, drift): the
// model learned from the capture, written and read back as `serve --table-model` does, holds the
// table where the simulator's camera reads it from the first frame perception sees; and the
// capture's bad input is refused with what and why.
#include "calibration/empty_table.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <unistd.h>

#include "calibration/live_calibration.hpp"
#include "calibration/virtual_rig.hpp"
#include "core/error.hpp"
#include "perception/pipeline.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"

namespace flowput::calibration {
namespace {

sim::Scenario desk_boxes(std::uint64_t seed) {
  sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("calib_boxes"), {"camera.noise.preset=real_desk"});
  sc.seed = seed;
  return sc;
}

VirtualRigConfig quiet_rig(std::uint64_t seed) { return VirtualRigConfig::ideal(1, seed); }

// What the simulator's camera reads on the empty table without its frame-to-frame noise: the same
// scenario and seed (the same bias field and warp), the targets gone, the random noise, flying
// pixels, dropouts and the 1 mm quantisation off, the desk's systematic errors on.
DepthImage true_table_reading(sim::Scenario sc) {
  sc.objects.clear();
  DepthNoiseConfig& n = sc.camera.noise;
  n.sigma_base_m = n.sigma_per_m = n.sigma_quadratic_per_m = 0;
  n.flying_probability = 0;
  n.random_dropout_rate = 0;
  n.depth_step_m = 0;
  sim::Simulator s(sc);
  BopFrame f;
  s.frame(0, f);
  return f.depth;
}

struct Errors {
  double rms_m = 0, p99_m = 0;
  int pixels = 0;
};

Errors errors(std::vector<double> e) {
  Errors r;
  r.pixels = static_cast<int>(e.size());
  if (e.empty()) return r;
  double sq = 0;
  for (double x : e) sq += x * x;
  r.rms_m = std::sqrt(sq / static_cast<double>(e.size()));
  for (double& x : e) x = std::abs(x);
  std::nth_element(e.begin(), e.begin() + static_cast<long>(0.99 * static_cast<double>(e.size())), e.end());
  r.p99_m = e[static_cast<size_t>(0.99 * static_cast<double>(e.size()))];
  return r;
}

TEST(EmptyTable, LoadedModelHoldsTheRealDesksTableFromTheFirstFrame) {
  for (std::uint64_t seed : {31u, 32u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const sim::Scenario sc = desk_boxes(seed);
    VirtualRig rig(sc, quiet_rig(seed));
    LivePrompt prompt;
    prompt.wait = [&](int view) {
      if (view < 0) rig.clear_table();
      else rig.move_targets(view);
    };
    LiveCalibrationConfig cfg;
    cfg.views = 1;
    const LiveCalibrationResult live = run_live_calibration(rig.camera(), rig.display(), prompt, cfg);
    ASSERT_TRUE(live.captured) << live.error;
    ASSERT_TRUE(live.result.ok);
    ASSERT_EQ(live.empty_table.size(), static_cast<size_t>(cfg.capture.empty_table_frames));

    // As `flowput calibrate` and `flowput serve --table-model` do: learned in the calibration's
    // table frame, written, read back for the calibration's camera.
    Pose T_table_camera = live.result.calibration.T_table_camera;
    const perception::TableModel learned = learn_empty_table(live.empty_table, T_table_camera);
    const std::string file = (std::filesystem::temp_directory_path() /
                              ("flowput_empty_table_" + std::to_string(getpid()) + "_" + std::to_string(seed) + ".bin")).string();
    learned.save(file);
    const CameraModel& cam = live.result.calibration.camera;
    perception::ModelDatabase db;
    perception::Perception perception(db, cam, T_table_camera);
    perception.table_model() = perception::TableModel::load(file, cam, perception.config().table_model);
    std::filesystem::remove(file);

    // The first frame perception sees (a new frame of the empty table, its own noise).
    sensor::SensorFrame first;
    ASSERT_TRUE(rig.camera().next(first));
    const perception::FrameResult r = perception.process(first.depth, 0.0);
    EXPECT_EQ(r.table.state, perception::TableState::ready) << "learned from the first frame on, not learning";
    EXPECT_TRUE(r.table.ok) << r.table.message;
    EXPECT_GT(r.table.learned_share, 0.5f);
    ASSERT_TRUE(perception.T_table_camera());
    const Pose& T = *perception.T_table_camera();

    // Against the simulator's reading of the table, per pixel, in height above the table frame,
    // over the table under the camera (the table's 1.6 m × 1 m less a 5 cm border).
    const DepthImage truth = true_table_reading(sc);
    const std::span<const float> heights = perception.table_model().heights();
    ASSERT_EQ(heights.size(), truth.data.size());
    std::vector<double> model_error, plane_error;
    for (int v = 0; v < truth.height; ++v)
      for (int u = 0; u < truth.width; ++u) {
        const size_t i = static_cast<size_t>(v) * truth.width + u;
        const float z = truth.data[i];
        if (!(z > 0) || !perception.table_model().learned(i)) continue;
        const Eigen::Vector3f p = T * cam.unproject(u, v, z).cast<float>();
        const Eigen::Vector3f pt = rig.simulator().T_table_camera() * cam.unproject(u, v, z).cast<float>();
        if (std::abs(pt.x()) > 0.75f || std::abs(pt.y()) > 0.45f) continue;
        model_error.push_back(heights[i] - p.z());
        plane_error.push_back(p.z());
      }
    const Errors m = errors(model_error), plane = errors(plane_error);
    std::printf("seed %llu: %d pixels; model − truth rms %.2f mm, p99 %.2f mm; the plane alone rms %.2f mm, p99 %.2f mm\n",
                static_cast<unsigned long long>(seed), m.pixels, 1e3 * m.rms_m, 1e3 * m.p99_m, 1e3 * plane.rms_m, 1e3 * plane.p99_m);
    ASSERT_GT(m.pixels, 50000) << "the table fills most of the 512 × 424 view";
    // The camera's noise at 0.95 m is σ ≈ 1.3 mm a frame; a mean of 30 frames σ/√30 ≈ 0.24 mm, the
    // Wiener shrinkage of a bias field of ≈ 1.3 mm towards the smooth table adds about as much:
    // 0.5 mm rms, and 1.5 mm (≈ 3 × that) for the 99th percentile.
    EXPECT_LT(m.rms_m, 0.0005);
    EXPECT_LT(m.p99_m, 0.0015);
    // The per-pixel model matters here: the plane alone is off by the sag, the boards and the bias.
    EXPECT_GT(plane.rms_m, 3 * m.rms_m);
  }
}

TEST(EmptyTable, NoFramesOrAChangingCameraIsRefused) {
  Pose T = Pose::Identity();
  try {
    learn_empty_table({}, T);
    ADD_FAILURE() << "learned from no frames";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "empty-table capture");
    EXPECT_NE(std::string(e.what()).find("no frames"), std::string::npos) << e.what();
  }
  std::vector<sensor::SensorFrame> frames(2);
  frames[0].camera = CameraModel::from_fov(64, 48, 1.2);
  frames[0].depth = DepthImage(64, 48);
  frames[1].camera = CameraModel::from_fov(32, 24, 1.2);
  frames[1].depth = DepthImage(32, 24);
  try {
    learn_empty_table(frames, T);
    ADD_FAILURE() << "learned from frames of two cameras";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 1 is 32x24, the first 64x48"), std::string::npos) << e.what();
  }
}

TEST(EmptyTable, NoDepthIsRefusedWithTheModelsReason) {
  std::vector<sensor::SensorFrame> frames(3);
  for (auto& f : frames) {
    f.camera = CameraModel::from_fov(64, 48, 1.2);
    f.depth = DepthImage(64, 48);  // all 0: no measurement (a covered lens)
  }
  Pose T = Pose::Identity();
  try {
    learn_empty_table(frames, T);
    ADD_FAILURE() << "learned a table from frames without depth";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("depth mostly invalid"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace flowput::calibration
