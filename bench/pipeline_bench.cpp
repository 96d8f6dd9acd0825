// Time per frame of the perception path (§8.1: 15.6 ms preprocessing, 1.2 ms recognition,
// 4.3 ms tracking, 19.9 ms in all) on cluttered_table: three tracked tangibles, three unknown
// objects (keyboard, mug, pen), printed matter and two hands.
//
// BM_PerceptionFrame: the recorded (true) table pose. BM_PerceptionFramePerturbed/DZ/TILT/MODEL/
// DESK/FOUND: the pipeline handed a table pose DZ micrometres too high (negative: too low) and
// tilted by TILT millidegrees about the table's x axis, or none (FOUND 1: it finds the table), with
// the per-pixel table model (MODEL 1) or height above the given plane alone (MODEL 0), on the
// kinect_v2 (DESK 0) or real_desk (DESK 1) noise preset. Counters: the median and 99th percentile
// of the frame time (total_ms, total_p99_ms), the clusters deferred and turned away per frame
// (mean); from one untimed pass over frames 0..39 scored against the truth: how many of the three
// tangibles were recognised in the first frame (recognised_first), tracked within 3 mm per axis
// and 5° in every frame from then on (tracked_ok), the share of object-frames within, and the
// worst errors (worst_mm, worst_deg).
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>

#include "perception/pipeline.hpp"
#include "perception/track_eval.hpp"
#include "sim/depth_noise.hpp"
#include "sim/simulator.hpp"

namespace {

using namespace flowput;

constexpr int kFrames = 40;  // the run's frames: 0 recognises, 1..39 track (then again, for the timing)

// cluttered_table with a depth noise preset (0: kinect_v2, white noise on a plane; 1: real_desk,
// the systematic errors of sim/desk_errors.hpp on).
struct Fixture {
  sim::Simulator sim;
  std::vector<BopFrame> frames;
  perception::ModelDatabase db;
  explicit Fixture(const char* preset) : sim(scenario(preset)) {
    for (int i = 0; i < kFrames; ++i) frames.push_back(sim.frame(i));
    for (size_t k = 0; k < sim.object_models().size(); ++k)
      db.add(perception::ObjectModel(sim.scenario().objects[k].name, sim.object_models()[k]));
  }
  static sim::Scenario scenario(const char* preset) {
    sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("cluttered_table"));
    sc.camera.noise = depth_noise_preset(preset);
    return sc;
  }
};

Fixture& fixture(int desk = 0) {
  static Fixture plain("kinect_v2"), real("real_desk");
  return desk ? real : plain;
}

double quantile(std::vector<double> v, double q) {
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}
double median(std::vector<double> v) { return quantile(std::move(v), 0.5); }

// How the pipeline is started: the table pose handed in (nullopt: none, it finds the table).
using MakePerception = std::function<std::unique_ptr<perception::Perception>(const Fixture&)>;

// One untimed pass over frames 0..39 with a fresh pipeline, scored against the simulator's truth
// in its table frame (track_eval.hpp: 3 mm per axis and 5°, modulo the model's symmetry):
// tangibles recognised in frame 0 and tracked within from then on, the share of object-frames
// within, the worst errors. The simulator's table frame is the physical table top, the frame the
// pipeline's poses are meant to be in: a pose handed in is that frame (off by the perturbation), a
// table found in the frames has its origin where the optical axis meets the table and x along the
// camera's x, which is the scenario's (look_at on the table, the image's x along the table's). The
// camera's own errors (real_desk: the depth drifted 1.7 mm deeper since calibration, the mount
// tilted 0.1°) are then errors of the reported poses, as they are for a user.
void score_tracking(benchmark::State& state, const Fixture& fx, const MakePerception& make) {
  const std::unique_ptr<perception::Perception> p = make(fx);
  perception::TrackEvalCriteria crit;
  for (size_t k = 0; k < fx.db.size(); ++k)
    crit.symmetry[fx.db.model(k).name()] = {fx.db.symmetry_order(k), fx.db.symmetry_axis(k)};
  std::vector<perception::GtPose> gt;
  std::vector<perception::EstimatedPose> est;
  int recognised_first = 0;
  for (int i = 0; i < kFrames; ++i) {
    const BopFrame& f = fx.frames[static_cast<size_t>(i)];
    const perception::FrameResult r = p->process(f.depth, i / 30.0);
    if (!p->T_table_camera()) continue;  // no table yet: nothing reported
    for (size_t k = 0; k < f.gt.size(); ++k)
      gt.push_back({i, fx.sim.scenario().objects[k].name, fx.sim.T_table_camera() * f.gt[k].T_camera_object, f.gt_info[k].visib_fract});
    for (const auto& o : r.objects) {
      est.push_back({i, o.model_name, o.id, o.T_table_object, o.status != perception::TrackStatus::lost});
      recognised_first += i == 0 && o.status == perception::TrackStatus::recognised;
    }
  }
  const auto ev = perception::evaluate_tracking(gt, est, crit);
  int within = 0, counted = 0, success = 0;
  float worst_mm = 0, worst_deg = 0;
  for (const auto& e : ev) {
    within += e.frames_within, counted += e.frames_counted, success += e.success;
    worst_mm = std::max(worst_mm, e.translation_max * 1e3f), worst_deg = std::max(worst_deg, e.rotation_max * 57.2958f);
  }
  state.counters["recognised_first"] = recognised_first;
  state.counters["tracked_ok"] = success;  // tangibles recognised and every counted frame within 3 mm / 5°
  state.counters["within_share"] = counted ? static_cast<double>(within) / counted : 0.0;
  state.counters["worst_mm"] = worst_mm;  // Euclidean, over the counted frames
  state.counters["worst_deg"] = worst_deg;
}

void run_frames(benchmark::State& state, int desk, const MakePerception& make) {
  Fixture& fx = fixture(desk);
  score_tracking(state, fx, make);
  const std::unique_ptr<perception::Perception> p = make(fx);
  p->process(fx.frames[0].depth, 0.0);  // recognise first: then every frame tracks three objects
  std::vector<double> pre, trk, rec, total;
  double deferred = 0, turned_away = 0;
  size_t i = 1;
  double t = 1 / 30.0;
  for (auto _ : state) {
    const perception::FrameResult r = p->process(fx.frames[i].depth, t);
    pre.push_back(r.timings.preprocess_ms);
    trk.push_back(r.timings.tracking_ms);
    rec.push_back(r.timings.recognition_ms);
    total.push_back(r.timings.total_ms);
    deferred += r.deferred, turned_away += r.turned_away;
    i = i % (fx.frames.size() - 1) + 1;  // frames 1..39, then again (the scene repeats its motion)
    t += 1 / 30.0;
  }
  state.counters["preprocess_ms"] = median(pre);
  state.counters["tracking_ms"] = median(trk);
  state.counters["recognition_ms"] = median(rec);
  state.counters["total_ms"] = median(total);
  state.counters["total_p99_ms"] = quantile(total, 0.99);
  state.counters["deferred"] = deferred / static_cast<double>(total.size());
  state.counters["turned_away"] = turned_away / static_cast<double>(total.size());
}

void BM_PerceptionFrame(benchmark::State& state) {
  run_frames(state, 0, [](const Fixture& fx) { return std::make_unique<perception::Perception>(fx.db, fx.sim.depth_camera(), fx.sim.T_table_camera()); });
}
BENCHMARK(BM_PerceptionFrame)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// DESK: the noise preset (0 kinect_v2, 1 real_desk). FOUND 1: no pose handed in, the pipeline
// finds the table in the frames (plane fit, then its table model); else the true pose moved by
// DZ micrometres along the table's normal and tilted TILT millidegrees about its x axis.
void BM_PerceptionFramePerturbed(benchmark::State& state) {
  const float dz = static_cast<float>(state.range(0)) * 1e-6f;
  const float tilt = static_cast<float>(state.range(1)) * 1e-3f * static_cast<float>(M_PI / 180);
  const Pose T_given_true = make_pose(Eigen::AngleAxisf(tilt, Eigen::Vector3f::UnitX()).toRotationMatrix(), Eigen::Vector3f(0, 0, dz));
  perception::PipelineConfig cfg;
  cfg.table_model.enabled = state.range(2) != 0;
  const bool found = state.range(4) != 0;
  run_frames(state, static_cast<int>(state.range(3)), [&](const Fixture& fx) {
    return found ? std::make_unique<perception::Perception>(fx.db, fx.sim.depth_camera(), cfg)
                 : std::make_unique<perception::Perception>(fx.db, fx.sim.depth_camera(), T_given_true * fx.sim.T_table_camera(), cfg);
  });
}
BENCHMARK(BM_PerceptionFramePerturbed)
    ->ArgNames({"dz_um", "tilt_mdeg", "model", "desk", "found"})
    ->Args({0, 0, 1, 0, 0})
    ->Args({2000, 0, 1, 0, 0})
    ->Args({-2000, 0, 1, 0, 0})
    ->Args({0, 300, 1, 0, 0})
    ->Args({2000, 300, 1, 0, 0})
    ->Args({2000, 0, 0, 0, 0})
    ->Args({0, 300, 0, 0, 0})
    ->Args({0, 0, 1, 0, 1})
    ->Args({0, 0, 1, 1, 0})
    ->Args({2000, 0, 1, 1, 0})
    ->Args({-2000, 0, 1, 1, 0})
    ->Args({0, 300, 1, 1, 0})
    ->Args({0, 0, 1, 1, 1})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
