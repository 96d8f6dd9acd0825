// Tracking the smallest tangible of issue 3, number 4 (3 × 3 × 1.5 cm): the minimum-size bench's
// motion (5 frames at rest, then a 5 cm slide at 10 cm/s, camera 95 cm above the table, Kinect v2
// noise), tracked from the true pose (recognition's job is not tested here) and scored against
// the simulator's ground truth with the paper's criterion (§8.2: 3 mm per axis, 5°).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

#include <unistd.h>

#include "core/angles.hpp"
#include "core/depth_cloud.hpp"
#include "io/mesh_io.hpp"
#include "perception/preprocess.hpp"
#include "perception/tracker.hpp"
#include "sim/scenario.hpp"
#include "sim/shapes.hpp"
#include "sim/simulator.hpp"
#include "table_truth.hpp"

namespace flowput::perception {
namespace {

// Yaw error modulo the square's quarter turn, in (−45°, 45°].
float square_yaw_error(const Pose& est, const Pose& truth) {
  const Eigen::Matrix3f R = est.linear() * truth.linear().transpose();
  float e = std::atan2(R(1, 0), R(0, 0));
  e -= (kPi / 2) * std::round(e / (kPi / 2));
  return std::abs(e);
}

struct SlideStats {
  float worst_axis = 0;   // metres, largest per-axis error over the frames
  float worst_yaw = 0;    // radians, modulo the quarter turn
  float max_observability = 0, min_observability = 1;  // yaw_observability() over the frames
  int rejected = 0;
};

// The bench's trial for `seed` (the same place, heading and direction draw), tracked from the true
// pose at frame 0 with `cfg` on preprocessing's above-table points (what the pipeline hands the tracker).
SlideStats slide(const std::string& model_file, std::uint64_t seed, const TrackerConfig& base) {
  std::mt19937 rng(static_cast<std::uint32_t>(seed * 7919 + 17));
  std::uniform_real_distribution<float> ux(-0.25f, 0.25f), uy(-0.15f, 0.15f), ua(-kPi, kPi), uyaw(0, 360);
  const float x = ux(rng), y = uy(rng), dir = ua(rng), yaw = uyaw(rng);
  char yaml[600];
  std::snprintf(yaml, sizeof yaml,
                "frames: 23\nseed: %llu\nobjects:\n  - {name: obj, model: %s, path: {waypoints: [[%.4f, %.4f], [%.4f, %.4f]], speed: 0.10, "
                "start: %.4f, yaw_offset_deg: %.2f}}\n",
                static_cast<unsigned long long>(seed), model_file.c_str(), static_cast<double>(x), static_cast<double>(y),
                static_cast<double>(x + 0.05f * std::cos(dir)), static_cast<double>(y + 0.05f * std::sin(dir)), 5 / 30.0,
                static_cast<double>(yaw));
  const sim::Simulator sim(sim::parse_scenario(yaml, "small_tracking_test"));
  const ObjectModel model("box", load_mesh(model_file));
  TrackerConfig cfg = base;
  cfg.camera_position_table = sim.T_table_camera().translation();
  // Points above the table as the pipeline models it, the truth above the true table top (table_truth.hpp).
  const testing::LearnedTable table(sim);
  auto truth_at = [&](double t) { return testing::truth_above_table(sim, sim.state_at(t).T_table_object[0], model.bounds()); };
  BopFrame f;
  sim.frame(0, f);
  TrackState state = start_track(truth_at(f.timestamp_s), f.timestamp_s);
  SlideStats st;
  for (int i = 1; i < sim.num_frames(); ++i) {
    sim.frame(i, f);
    const PreprocessResult pre = table.preprocess(f.depth);
    const TrackResult r = track(state, pre.above_points_table, model, f.timestamp_s, cfg);
    state = r.state;
    st.rejected += r.reason.empty() ? 0 : 1;
    IcpConfig prior;
    prior.planar = true;
    prior.use_prior = cfg.motion_prior;
    prior.prior_yaw_sigma = cfg.prior_yaw_sigma;
    prior.noise_sigma = cfg.prior_noise_sigma;
    const float a = yaw_observability(r.icp.yaw_information, prior);
    st.max_observability = std::max(st.max_observability, a);
    st.min_observability = std::min(st.min_observability, a);
    const Pose truth = truth_at(f.timestamp_s);
    st.worst_axis = std::max(st.worst_axis, (state.T_table_object.translation() - truth.translation()).cwiseAbs().maxCoeff());
    st.worst_yaw = std::max(st.worst_yaw, square_yaw_error(state.T_table_object, truth));
  }
  return st;
}

struct TempModel {
  std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("flowput_small_tracking_" + std::to_string(::getpid()) + ".ply");
  TempModel() { save_ply(path.string(), sim::box(0.03f, 0.03f, 0.015f)); }
  ~TempModel() { std::filesystem::remove(path); }
};

// Seeds 100, 102 and 103 are trials of the minimum-size bench where, before
// TrackerConfig::yaw_rate_observability, the yaw drifted past 5° during the slide (5.2°, 13.7° and
// 5.5° in the whole pipeline, from recognition's pose). From the true pose, as here, the drift
// without it stays under 5° on these seeds (measured 1.6°, 3.9°, 4.5°) but is 4× the yaw error
// with it (0.55°, 0.78°, 0.94°), which the last check compares.
TEST(SmallTracking, ThreeCentimetreBoxSlidingIsTrackedWithin3mmAnd5Degrees) {
  const TempModel file;
  TrackerConfig without;
  without.yaw_rate_observability = false;
  float yaw_with = 0, yaw_without = 0;
  for (const std::uint64_t seed : {100u, 102u, 103u}) {
    const SlideStats st = slide(file.path.string(), seed, TrackerConfig{});
    const SlideStats old = slide(file.path.string(), seed, without);
    std::printf("seed %llu: worst %.2f mm / %.2f deg, yaw observability %.2f..%.2f (without the rate's observability gain: %.2f mm / %.2f deg)\n",
                static_cast<unsigned long long>(seed), st.worst_axis * 1e3f, st.worst_yaw / kDeg, st.min_observability,
                st.max_observability, old.worst_axis * 1e3f, old.worst_yaw / kDeg);
    // The paper's criterion on every frame (§8.2). Measured: 1.3–1.9 mm and 0.9–2.6° over these
    // seeds; the per-frame yaw of this box from its points alone scatters by 2–3° (σ), so the
    // 5° bound is the criterion itself, not a margin over one run.
    EXPECT_EQ(st.rejected, 0) << "seed " << seed;
    EXPECT_LE(st.worst_axis, 0.003f) << "seed " << seed;
    EXPECT_LE(st.worst_yaw, 5 * kDeg) << "seed " << seed;
    // The cause: the points carry a small share of the yaw (the flat top fixes nothing but z).
    EXPECT_LT(st.max_observability, 0.6f) << "seed " << seed;
    yaw_with += st.worst_yaw;
    yaw_without += old.worst_yaw;
  }
  // The drift it guards against: without the observability gain the worst yaw of these seeds adds
  // up to ≈ 4× what it does with it; half is far from both.
  EXPECT_LT(yaw_with, 0.5f * yaw_without);
}

// The gain is g × α² and α comes from the points' yaw information against the prior's: equal
// information gives α = 1/2, none gives 0, no prior gives 1, and the option off gives 1.
TEST(SmallTracking, YawRateGainFollowsTheYawObservability) {
  IcpConfig icp;
  icp.planar = true;
  icp.use_prior = true;
  icp.prior_yaw_sigma = 0.0175f;
  icp.noise_sigma = 0.0015f;
  const float prior_information = (0.0015f * 0.0015f) / (0.0175f * 0.0175f);
  EXPECT_NEAR(yaw_observability(prior_information, icp), 0.5f, 1e-5f);
  EXPECT_NEAR(yaw_observability(0, icp), 0.0f, 1e-6f);
  EXPECT_NEAR(yaw_observability(1e6f, icp), 1.0f, 1e-5f);
  TrackerConfig cfg;
  EXPECT_NEAR(yaw_rate_gain(prior_information, icp, cfg), 0.25f, 1e-5f);
  cfg.yaw_rate_observability = false;
  EXPECT_EQ(yaw_rate_gain(0, icp, cfg), 1.0f);
  icp.use_prior = false;
  EXPECT_EQ(yaw_observability(0, icp), 1.0f);
  icp.use_prior = true;
  icp.planar = false;  // 6 DoF: no prior, and no yaw information to weigh
  EXPECT_EQ(yaw_observability(0, icp), 1.0f);
}

}  // namespace
}  // namespace flowput::perception
