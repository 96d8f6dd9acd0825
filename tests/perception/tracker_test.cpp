#include "perception/tracker.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <span>

#include "core/depth_cloud.hpp"
#include "perception/preprocess.hpp"
#include "perception/scene_pixels.hpp"
#include "sim/scenario.hpp"
#include "sim/shapes.hpp"
#include "sim/simulator.hpp"
#include "table_truth.hpp"

namespace flowput::perception {
namespace {

constexpr float kDeg = static_cast<float>(M_PI / 180.0);

// Every pixel with depth, in the table frame, kept when more than 2.5 mm above the table under
// it (the paper's height threshold, §4.1.2; the table as the pipeline models it, table_truth.hpp):
// what preprocessing will hand the tracker, z above that table. truth(): the simulator's pose,
// z above its true table top (table_truth.hpp).
class ScenePoints {
 public:
  explicit ScenePoints(const sim::Simulator& sim) : sim_(sim), table_(sim) {}
  std::vector<Eigen::Vector3f> operator()(const BopFrame& f) const {
    std::vector<Eigen::Vector3f> pts;
    for (size_t i = 0; i < table_.rays.size(); ++i) {
      const float z = f.depth.data[i];
      if (z <= 0) continue;
      Eigen::Vector3f p = table_.T_table_camera * (table_.rays[i] * z);
      p.z() -= table_.under(i);
      if (p.z() > 0.0025f) pts.push_back(p);
    }
    return pts;
  }
  Pose truth(const BopFrame& f, size_t k = 0) const {
    const Pose T = f.T_camera_world.inverse() * f.gt[k].T_camera_object;
    return testing::truth_above_table(sim_, T, sim_.object_models()[k].bounds());
  }

 private:
  const sim::Simulator& sim_;
  testing::LearnedTable table_;
};

TrackerConfig camera_config(const sim::Simulator& s) {
  TrackerConfig cfg;
  cfg.camera_position_table = s.T_table_camera().translation();
  return cfg;
}

struct RunStats {
  int frames = 0, rejected = 0, lost = 0;
  float max_translation = 0, max_rotation = 0;  // metres, radians: worst frame against the truth
  float min_confidence = 1;
  double track_ms = 0;
};

// Tracks object 0 over frames [first, last] from its true pose at `first` (recognition's job).
RunStats run_path(float share, float speed, int first, int last, bool planar = true) {
  const sim::Simulator sim(sim::load_scenario(sim::resolve_scenario("occlusion_path"),
                                               {"occluders[0].share=" + std::to_string(share), "objects[0].path.speed=" + std::to_string(speed)}));
  const ObjectModel model("relief", sim.object_models()[0]);
  TrackerConfig cfg = camera_config(sim);
  cfg.planar = planar;
  ScenePoints scene_points(sim);
  BopFrame f;
  sim.frame(first, f);
  TrackState state = start_track(scene_points.truth(f), f.timestamp_s);
  RunStats st;
  last = std::min(last, sim.num_frames() - 1);
  for (int i = first + 1; i <= last; ++i) {
    sim.frame(i, f);
    const auto scene = scene_points(f);
    const auto t0 = std::chrono::steady_clock::now();
    const TrackResult r = track(state, scene, model, f.timestamp_s, cfg);
    st.track_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    state = r.state;
    const Pose truth = scene_points.truth(f);
    ++st.frames;
    st.rejected += r.reason.empty() ? 0 : 1;
    st.lost += r.lost ? 1 : 0;
    st.max_translation = std::max(st.max_translation, translation_distance(state.T_table_object, truth));
    st.max_rotation = std::max(st.max_rotation, rotation_distance(state.T_table_object, truth));
    st.min_confidence = std::min(st.min_confidence, r.state.confidence);
  }
  std::printf("%s share %.2f speed %.2f frames %d..%d: max error %.2f mm %.2f deg, rejected %d lost %d, min confidence %.2f, %.2f ms a step\n", planar ? "planar" : "6-DoF", share,
              speed, first, last, st.max_translation * 1e3f, st.max_rotation / kDeg, st.rejected, st.lost, st.min_confidence,
              st.track_ms / std::max(1, st.frames));
  return st;
}

TEST(Tracker, PathAt10cmsWith50PercentOcclusion) {
  const RunStats s = run_path(0.5f, 0.10f, 0, 704);
  EXPECT_EQ(s.lost, 0);
  EXPECT_LT(s.max_translation, 0.003f);
  EXPECT_LT(s.max_rotation, 5 * kDeg);
}

TEST(Tracker, PathAt25cmsWithoutOcclusion) {
  const RunStats s = run_path(0.0f, 0.25f, 0, 300);
  EXPECT_EQ(s.lost, 0);
  EXPECT_LT(s.max_translation, 0.003f);
  EXPECT_LT(s.max_rotation, 5 * kDeg);
}

TEST(Tracker, PathAt25cmsWith50PercentOcclusion) {
  const RunStats s = run_path(0.5f, 0.25f, 0, 300);
  EXPECT_EQ(s.lost, 0);
  EXPECT_LT(s.max_translation, 0.003f);
  EXPECT_LT(s.max_rotation, 5 * kDeg);
}

// Why planar is the default: 6-DoF lets the half-covered relief tilt and slide off during the
// turn at 25 cm/s (measured: 86 mm / 44° worst, 47 lost frames; planar: 1.4 mm / 2.1°, none).
// Both trackers run on the same frames: 6-DoF must lose or reject frames where planar loses
// none, and its worst error must exceed planar's and §8.2's 3 mm / 5°.
TEST(Tracker, SixDofTracksWorseThanPlanarUnderOcclusion) {
  const RunStats planar = run_path(0.5f, 0.25f, 0, 300, true);
  const RunStats six = run_path(0.5f, 0.25f, 0, 300, false);
  EXPECT_EQ(planar.lost, 0);
  EXPECT_GT(six.lost + six.rejected, planar.lost + planar.rejected);
  EXPECT_GT(six.max_translation, planar.max_translation);
  EXPECT_TRUE(six.max_translation > 0.003f || six.max_rotation > 5 * kDeg)
      << "6-DoF met the 3 mm / 5° criterion: " << six.max_translation * 1e3f << " mm, " << six.max_rotation / kDeg << " deg";
}

// The limits beyond the brief, by hand: --gtest_also_run_disabled_tests --gtest_filter='*Sweep*'.
// Measured (planar, whole path): 50 % occluded holds at 25, 35 and 50 cm/s (≤ 1.8 mm, ≤ 2.2°);
// 70 % stays tracked at 25 cm/s but misses the 3 mm / 5° criterion (4.6 mm, 4.9°; at 35 and
// 50 cm/s 2 lost frames); 80 % and 90 % are lost. The 70 % error is ICP's, not the confidence's:
// lowering min_confidence to 0.2 leaves it at 4.8 mm.
// The occlusion × speed grid (§8.2, Fig. 8) is a benchmark: bench/occlusion_bench.cpp.

// A relief map resting on the table, and the same scene with the relief 30 cm away.
sim::Scenario resting(float x) {
  return sim::parse_scenario("frames: 60\nseed: 5\nobjects:\n  - {name: relief, model: relief_map, pose: [" + std::to_string(x) +
                                 ", 0.02, 20]}\n",
                             "rest.yaml");
}

TEST(Tracker, AStalePredictionAfterAGapDoesNotHoldThePose) {
  // Frames stop for a second (a stalled camera, or a test that jumps ahead) while the state still
  // has the velocity of a push: the prediction is 1.5 cm off (inside the crop margin). The motion prior's sigmas grow with the
  // frames missed (TrackerConfig::prior_frame_period), so the points, not the stale prediction,
  // decide the pose.
  // The 10 × 6 × 3 cm block of the touch tests: few points, where the prior weighs most.
  const sim::Simulator sim(sim::parse_scenario("frames: 40\nseed: 5\nobjects:\n  - {name: block, model: box_10x6x3, pose: [0.12, 0.0, 0]}\n",
                                               "block.yaml"));
  const ObjectModel model("block", sim.object_models()[0]);
  TrackerConfig cfg = camera_config(sim);
  cfg.max_extrapolation_s = 1e9f;  // the prediction runs on over the whole gap: the prior alone is tested
  ScenePoints scene_points(sim);
  BopFrame f;
  sim.frame(0, f);
  const Pose truth = scene_points.truth(f);
  TrackState state = start_track(truth, f.timestamp_s);
  state.velocity = Eigen::Vector3f(0.015f, 0, 0);  // m/s: the last frames' push
  sim.frame(30, f);                                // 1 s later
  const TrackResult r = track(state, scene_points(f), model, f.timestamp_s, cfg);
  ASSERT_TRUE(r.reason.empty()) << r.reason;
  EXPECT_GT(translation_distance(r.T_table_predicted, truth), 0.012f) << "the prediction is stale";
  // One frame from 1.5 cm off: within 2 mm (the block's few side points converge the rest over
  // the next frames; TouchSim.FindsTouchesOnEverySurfaceTypeAtTheRightPlace, whose segments jump
  // ahead in time, caught the stale prior holding it 2.7 cm off over a touch's frames).
  EXPECT_LT(translation_distance(r.state.T_table_object_raw, truth), 0.002f);
  // With the prior held at its one-frame sigmas (as before the fix) the pose stays off.
  cfg.prior_frame_period = 1e9f;
  const TrackResult held = track(state, scene_points(f), model, f.timestamp_s, cfg);
  EXPECT_GT(translation_distance(held.state.T_table_object_raw, truth), translation_distance(r.state.T_table_object_raw, truth) + 0.0003f);
}

TEST(Tracker, AfterAGapThePredictionRunsTheVelocityOnForMaxExtrapolationAtMost) {
  // A hand's last push (or an ICP slip under it) leaves a velocity of 5-8 cm/s on a box that then
  // stands still, and the frames stop for 1-1.5 s: run on over the whole gap, the prediction
  // would be 5-12 cm off, beyond the crop's margin (2 cm); capped at max_extrapolation_s it is
  // at most 1.6 cm off and the box is found where it stands. Boxes, places, directions and gaps vary.
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> speed(0.05f, 0.08f), angle(-3.1f, 3.1f), x(-0.2f, 0.2f), y(-0.1f, 0.15f), gap(1.0f, 1.5f);
  const char* models[] = {"box_5x5x2", "box_10x6x3", "box_5x5x2"};
  for (int trial = 0; trial < 3; ++trial) {
    char yaml[200];
    std::snprintf(yaml, sizeof yaml, "frames: 60\nseed: %d\nobjects:\n  - {name: box, model: %s, pose: [%.3f, %.3f, 0]}\n", 20 + trial,
                  models[trial], x(rng), y(rng));
    const sim::Simulator sim(sim::parse_scenario(yaml, "gap.yaml"));
    const ObjectModel model("box", sim.object_models()[0]);
    TrackerConfig cfg = camera_config(sim);
    ScenePoints scene_points(sim);
    BopFrame f;
    sim.frame(0, f);
    const Pose truth = scene_points.truth(f);
    TrackState state = start_track(truth, f.timestamp_s);
    const float a = angle(rng), v = speed(rng);
    state.velocity = v * Eigen::Vector3f(std::cos(a), std::sin(a), 0);
    const int frames = static_cast<int>(std::lround(gap(rng) * 30));
    sim.frame(frames, f);
    const TrackResult r = track(state, scene_points(f), model, f.timestamp_s, cfg);
    EXPECT_LE(translation_distance(r.T_table_predicted, truth), v * cfg.max_extrapolation_s + 1e-4f) << trial;
    EXPECT_TRUE(r.reason.empty()) << trial << ": " << r.reason;
    EXPECT_LT(translation_distance(r.state.T_table_object_raw, truth), 0.003f) << trial;  // one frame's convergence from ≤ 1.6 cm (as above: 2 mm, plus the small box's side)
    // Run on over the whole gap, the crop misses the box.
    cfg.max_extrapolation_s = 1e9f;
    const TrackResult stale = track(state, scene_points(f), model, f.timestamp_s, cfg);
    EXPECT_GT(translation_distance(stale.T_table_predicted, truth), 0.02f) << trial;
    EXPECT_FALSE(stale.reason.empty() && translation_distance(stale.state.T_table_object_raw, truth) < 0.003f) << trial << ": the stale prediction found it too";
  }
}

TEST(Tracker, PoseAtRestIsSteadyAndUnbiased) {
  const sim::Simulator sim(resting(0.05f));
  const ObjectModel model("relief", sim.object_models()[0]);
  const TrackerConfig cfg = camera_config(sim);
  ScenePoints scene_points(sim);
  BopFrame f;
  sim.frame(0, f);
  const Pose truth = scene_points.truth(f);
  // Start 2 mm and 1° off, as a recognised pose might be: the track settles onto the object.
  TrackState state = start_track(Pose(Eigen::Translation3f(0.002f, 0, 0)) * truth * Eigen::AngleAxisf(kDeg, Eigen::Vector3f::UnitZ()),
                                 f.timestamp_s);
  std::vector<Pose> poses, raw;
  for (int i = 1; i < 60; ++i) {
    sim.frame(i, f);
    const TrackResult r = track(state, scene_points(f), model, f.timestamp_s, cfg);
    ASSERT_TRUE(r.reason.empty()) << i << ": " << r.reason;
    state = r.state;
    if (i >= 30) {
      EXPECT_FALSE(state.moving) << i;
      poses.push_back(state.T_table_object);
      raw.push_back(state.T_table_object_raw);
    }
  }
  // Jitter: RMS distance of the last 30 poses from their mean (translation) and from the first
  // (rotation; all are within a fraction of a degree, so that is the spread).
  auto jitter = [](const std::vector<Pose>& ps, float& t_rms, float& r_rms) {
    Eigen::Vector3f mean = Eigen::Vector3f::Zero();
    for (const auto& p : ps) mean += p.translation() / static_cast<float>(ps.size());
    double t2 = 0, r2 = 0;
    std::vector<float> rot;
    for (const auto& p : ps) rot.push_back(Eigen::AngleAxisf(Eigen::Matrix3f(ps[0].linear().transpose() * p.linear())).angle());
    float rmean = 0;
    for (float a : rot) rmean += a / static_cast<float>(rot.size());
    for (size_t k = 0; k < ps.size(); ++k) {
      t2 += (ps[k].translation() - mean).squaredNorm();
      r2 += (rot[k] - rmean) * (rot[k] - rmean);
    }
    t_rms = static_cast<float>(std::sqrt(t2 / ps.size()));
    r_rms = static_cast<float>(std::sqrt(r2 / ps.size()));
  };
  float t_s = 0, r_s = 0, t_r = 0, r_r = 0;
  jitter(poses, t_s, r_s);
  jitter(raw, t_r, r_r);
  std::printf("at rest: smoothed jitter %.3f mm %.3f deg, raw ICP %.3f mm %.3f deg, error %.2f mm %.2f deg\n", t_s * 1e3f, r_s / kDeg,
              t_r * 1e3f, r_r / kDeg, translation_distance(state.T_table_object, truth) * 1e3f,
              rotation_distance(state.T_table_object, truth) / kDeg);
  EXPECT_LT(t_s, 0.0003f);
  EXPECT_LT(r_s, 0.1f * kDeg);
  EXPECT_LE(t_s, t_r);  // the filter does smooth
  EXPECT_LT(translation_distance(state.T_table_object, truth), 0.002f);
  EXPECT_LT(rotation_distance(state.T_table_object, truth), 1 * kDeg);
}

// The 5 × 5 × 2 cm piece of the benchmark scene (cluttered_table: at rest, hands touching the
// objects beside it), tracked from its true pose. Its top is a flat square: only the few wall
// and rim pixels fix the yaw, and flying pixels along its silhouette sit millimetres off the
// walls. Returns the median and max rotation error of the reported pose (radians).
std::pair<float, float> piece_yaw_error(const TrackerConfig& base) {
  const sim::Simulator sim(sim::load_scenario(sim::resolve_scenario("cluttered_table")));
  size_t k = 0;
  while (sim.scenario().objects[k].name != "piece") ++k;
  const ObjectModel model("piece", sim.object_models()[k]);
  TrackerConfig cfg = base;
  cfg.camera_position_table = sim.T_table_camera().translation();
  ScenePoints scene_points(sim);
  BopFrame f;
  sim.frame(0, f);
  TrackState state = start_track(scene_points.truth(f, k), f.timestamp_s);
  std::vector<float> err;
  for (int i = 1; i < sim.num_frames(); ++i) {
    sim.frame(i, f);
    const TrackResult r = track(state, scene_points(f), model, f.timestamp_s, cfg);
    EXPECT_TRUE(r.reason.empty()) << i << ": " << r.reason;
    state = r.state;
    err.push_back(rotation_distance(state.T_table_object, scene_points.truth(f, k)));
  }
  std::sort(err.begin(), err.end());
  return {err[err.size() / 2], err.back()};
}

TEST(Tracker, SmallSquarePieceYawIsSteadyAtRest) {
  const auto [median, max] = piece_yaw_error({});
  TrackerConfig plain;  // the tracker before the robust kernel and the motion prior
  plain.tukey_scale = 0;
  plain.motion_prior = false;
  const auto [median0, max0] = piece_yaw_error(plain);
  std::printf("5 cm piece at rest: yaw error median %.2f max %.2f deg (plain ICP: %.2f / %.2f deg)\n", median / kDeg, max / kDeg,
              median0 / kDeg, max0 / kDeg);
  // Measured: 0.37° / 1.75° against plain ICP's 1.71° / 7.34° (the pipeline bench saw 1.33° /
  // 4.99° for plain ICP from the recognised pose). The bounds leave room for the noise of other
  // seeds and are far below what plain ICP does.
  EXPECT_LT(median, 0.75f * kDeg);
  EXPECT_LT(max, 3.0f * kDeg);
  EXPECT_LT(median, 0.5f * median0);
  EXPECT_LT(max, 0.5f * max0);
}

// The confidence of a pose as the tracker computes it, with ICP's inlier statistics at that pose
// (zero iterations: align_icp only measures).
Confidence confidence_at(const std::vector<Eigen::Vector3f>& scene, const ObjectModel& model, const Pose& T, const TrackerConfig& cfg,
                         float* inlier_share = nullptr) {
  IcpConfig icp;
  icp.cutoffs = {cfg.cutoffs.back()};
  icp.max_iterations_per_stage = 0;
  const auto box = points_in_model_box(scene, model, T, cfg.box_margin);
  const IcpResult r = align_icp(box, model, T, icp);
  if (inlier_share) *inlier_share = r.inlier_share;
  return confidence_of(scene, model, T, r.inlier_rms, cfg);
}

TEST(Tracker, ConfidenceDropsOnWrongPosesAndTheWrongModel) {
  const sim::Simulator sim(resting(0.05f));
  const ObjectModel model("relief", sim.object_models()[0]);
  const Aabb b = model.bounds();
  const ObjectModel block("block", sim::box(b.size().x(), b.size().y(), b.size().z()));  // same size, wrong shape
  const ObjectModel car("car", sim::toy_car());
  const TrackerConfig cfg = camera_config(sim);
  ScenePoints scene_points(sim);
  const BopFrame f = sim.frame(3);
  const auto scene = scene_points(f);
  const Pose truth = scene_points.truth(f);
  // The block's frame: centred box standing on z = 0; the relief's bounds centre maps onto it.
  const Pose block_pose = truth * Pose(Eigen::Translation3f(b.center().x(), b.center().y(), b.min.z() + b.size().z() / 2));
  struct Case {
    const char* name;
    const ObjectModel* m;
    Pose T;
  };
  const Case cases[] = {
      {"shifted 1 cm", &model, Pose(Eigen::Translation3f(0.01f, 0, 0)) * truth},
      {"shifted 1 cm sideways", &model, Pose(Eigen::Translation3f(0, 0.01f, 0)) * truth},
      {"rotated 20 deg", &model, truth * Eigen::AngleAxisf(20 * kDeg, Eigen::Vector3f::UnitZ())},
      {"rotated 180 deg", &model, truth * Eigen::AngleAxisf(static_cast<float>(M_PI), Eigen::Vector3f::UnitZ())},
      {"block of the same size", &block, block_pose},
      {"toy car", &car, truth},
  };
  float share = 0;
  const Confidence right = confidence_at(scene, model, truth, cfg, &share);
  std::printf("right pose: confidence %.2f (explained %.2f free %.2f residual %.2f), inlier share %.2f\n", right.value, right.explained,
              right.free_space, right.residual, share);
  EXPECT_GT(right.value, 0.7f);
  for (const Case& c : cases) {
    const Confidence w = confidence_at(scene, *c.m, c.T, cfg, &share);
    std::printf("%s: confidence %.2f (explained %.2f free %.2f residual %.2f), inlier share %.2f\n", c.name, w.value, w.explained,
                w.free_space, w.residual, share);
    EXPECT_LT(w.value, cfg.min_confidence) << c.name;
    EXPECT_LT(w.value, 0.6f * right.value) << c.name;
  }
}

// cluttered_table with what the pixel-window tests share: its pixel rays, their bounds and a
// model per object.
struct ClutteredTable {
  sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("cluttered_table"));
  sim::Simulator sim{sc};
  std::vector<Eigen::Vector3f> rays = pixel_rays(sim.depth_camera());
  testing::LearnedTable table{sim};  // the points above the table as the pipeline models it
  RayBounds bounds{rays, sim.depth_camera().width, sim.depth_camera().height, table.T_table_camera};
  std::vector<ObjectModel> models;
  ClutteredTable() {
    for (size_t k = 0; k < sim.object_models().size(); ++k) models.emplace_back(sc.objects[k].name, sim.object_models()[k]);
  }
};

TEST(Tracker, ConfidenceOnThePixelsUnderItsRaysIsTheWholeFrames) {
  // TrackerConfig::scene_pixels: the confidence then looks only at the points on the pixels whose
  // rays enter its grid's cone. Against the pass over the whole frame, on cluttered_table (hands,
  // a mug and a keyboard over and beside the tangibles: occluders above a box are what the cone
  // must keep), at the true poses and at wrong ones: every field equal, exactly — the same points
  // pass the same tests, and the cells do not depend on the order.
  const ClutteredTable t;
  const TrackerConfig whole = camera_config(t.sim);
  int compared = 0, occluded = 0, rated = 0;
  for (int i : {0, 12, 25, 37}) {
    const BopFrame f = t.sim.frame(i);
    const PreprocessResult pre = t.table.preprocess(f.depth);
    const ScenePixels scene{&pre.above_points_table, &pre.above_pixels, &t.bounds};
    TrackerConfig windowed = whole;
    windowed.scene_pixels = &scene;
    const sim::SceneState st = t.sim.state_at(f.timestamp_s);
    for (size_t k = 0; k < t.models.size(); ++k) {
      const Pose truth = testing::truth_above_table(t.sim, st.T_table_object[k], t.models[k].bounds());
      const Pose poses[] = {truth, Pose(Eigen::Translation3f(0.01f, 0, 0)) * truth, Pose(Eigen::Translation3f(0, -0.03f, 0.005f)) * truth,
                            truth * Eigen::AngleAxisf(20 * kDeg, Eigen::Vector3f::UnitZ()),
                            truth * Eigen::AngleAxisf(static_cast<float>(M_PI), Eigen::Vector3f::UnitZ())};
      for (const Pose& T : poses) {
        const Confidence a = confidence_of(pre.above_points_table, t.models[k], T, 0.0012f, whole);
        const Confidence b = confidence_of(pre.above_points_table, t.models[k], T, 0.0012f, windowed);
        EXPECT_EQ(a.value, b.value) << t.sc.objects[k].name << " frame " << i;
        EXPECT_EQ(a.explained, b.explained);
        EXPECT_EQ(a.free_space, b.free_space);
        EXPECT_EQ(a.residual, b.residual);
        EXPECT_EQ(a.visible_cells, b.visible_cells);
        EXPECT_EQ(a.occluded_cells, b.occluded_cells);
        ++compared;
        occluded += a.occluded_cells > 0;
        rated += a.visible_cells >= whole.min_visible_cells;
      }
    }
  }
  // Meaningful only with occluders in front of some models and most poses rated.
  EXPECT_EQ(compared, 60);
  EXPECT_GT(occluded, 5);
  EXPECT_GT(rated, 50);
}

TEST(Tracker, APreCroppedSceneTracksAsTheWholeOne) {
  // TrackerConfig::icp_points_in_box: the pipeline hands track() the box's crop it has made from
  // the pixels under the box, and track() then does not crop again. Against track() cropping the
  // whole frame itself, on cluttered_table from the true poses and from poses 8 mm and 10° off
  // (the crop then differs from the object's own points): every pose bit and count equal.
  const ClutteredTable t;
  const TrackerConfig whole = camera_config(t.sim);
  int compared = 0, accepted = 0;
  const BopFrame f0 = t.sim.frame(10);
  const sim::SceneState st0 = t.sim.state_at(f0.timestamp_s);
  const BopFrame f = t.sim.frame(11);
  const PreprocessResult pre = t.table.preprocess(f.depth);
  const ScenePixels scene{&pre.above_points_table, &pre.above_pixels, &t.bounds};
  for (size_t k = 0; k < t.models.size(); ++k) {
    const Pose truth = testing::truth_above_table(t.sim, st0.T_table_object[k], t.models[k].bounds());
    for (const Pose& T : {truth, Pose(Eigen::Translation3f(0.008f, 0, 0)) * truth * Pose(Eigen::AngleAxisf(10 * kDeg, Eigen::Vector3f::UnitZ()))}) {
      const TrackState s = start_track(T, f0.timestamp_s);
      const TrackResult a = track(s, pre.above_points_table, t.models[k], f.timestamp_s, whole);
      std::vector<Eigen::Vector3f> crop;
      points_in_box(scene, t.models[k].bounds(), predicted_pose(s, f.timestamp_s), whole.box_margin, crop);
      TrackerConfig pre_cropped = whole;
      pre_cropped.icp_points_in_box = true;
      const TrackResult b = track(s, crop, pre.above_points_table, t.models[k], f.timestamp_s, pre_cropped);
      EXPECT_TRUE(a.state.T_table_object.matrix() == b.state.T_table_object.matrix()) << t.sc.objects[k].name;
      EXPECT_TRUE(a.icp.T_table_object.matrix() == b.icp.T_table_object.matrix()) << t.sc.objects[k].name;
      EXPECT_EQ(a.box_points, b.box_points);
      EXPECT_EQ(a.icp.inliers, b.icp.inliers);
      EXPECT_EQ(a.confidence.value, b.confidence.value);
      EXPECT_EQ(a.reason, b.reason);
      ++compared;
      accepted += a.reason.empty();
    }
  }
  EXPECT_EQ(compared, 6);
  EXPECT_GE(accepted, 3);  // the true poses at least: the comparison covers tracked frames
}

TEST(Tracker, LossIsReportedWithinTwoFramesWhenTheObjectIsGone) {
  const sim::Simulator here(resting(0.05f)), away(resting(-0.25f));
  const ObjectModel model("relief", here.object_models()[0]);
  const TrackerConfig cfg = camera_config(here);
  ScenePoints scene_points(here);
  for (const bool empty : {true, false}) {
    BopFrame f = here.frame(0);
    TrackState state = start_track(scene_points.truth(f), f.timestamp_s);
    for (int i = 1; i < 5; ++i) {
      f = here.frame(i);
      state = track(state, scene_points(f), model, f.timestamp_s, cfg).state;
    }
    // The object is taken away (its points vanish), or it jumped 30 cm between two frames.
    int lost_at = -1;
    for (int i = 5; i < 10 && lost_at < 0; ++i) {
      f = away.frame(i);
      const auto scene = empty ? std::vector<Eigen::Vector3f>{} : scene_points(f);
      const TrackResult r = track(state, scene, model, f.timestamp_s, cfg);
      EXPECT_FALSE(r.reason.empty());
      EXPECT_LT(r.state.confidence, cfg.min_confidence);
      if (r.lost) lost_at = i;
      state = r.state;
    }
    EXPECT_GE(lost_at, 5);
    EXPECT_LE(lost_at, 6) << (empty ? "no points" : "jumped away");
  }
}

TEST(Tracker, AHandOverTheObjectDoesNotLoseIt) {
  // A rejected frame or two coasts on the prediction; the track is lost only after frames_to_lose.
  TrackerConfig cfg;
  cfg.frames_to_lose = 3;
  const ObjectModel model("box", sim::box(0.05f, 0.05f, 0.02f));
  TrackState s = start_track(planar_pose(0.1f, 0, 0, 0), 0);
  s.velocity = Eigen::Vector3f(0.1f, 0, 0);
  TrackResult r = track(s, {}, model, 0.1, cfg);
  EXPECT_FALSE(r.lost);
  EXPECT_EQ(r.state.frames_lost, 1);
  EXPECT_NEAR(r.state.T_table_object.translation().x(), 0.11f, 1e-5);  // coasted on the velocity
  r = track(r.state, {}, model, 0.2, cfg);
  EXPECT_FALSE(r.lost);
  r = track(r.state, {}, model, 0.3, cfg);
  EXPECT_TRUE(r.lost);
  EXPECT_EQ(r.state.frames_lost, 3);
}

}  // namespace
}  // namespace flowput::perception
