// Time per frame of the perception path (§8.1: 15.6 ms preprocessing, 1.2 ms recognition,
// 4.3 ms tracking, 19.9 ms in all) on cluttered_table: three tracked tangibles, three unknown
// objects (keyboard, mug, pen), printed matter and two hands.
//
// BM_PerceptionFrame: the recorded (true) table pose. BM_PerceptionFramePerturbed/DZ/TILT/MODEL:
// the pipeline handed a table pose DZ micrometres too high (negative: too low) and tilted by
// TILT millidegrees about the table's x axis, with the per-pixel table model (MODEL 1) or height
// above the given plane alone (MODEL 0). Counters: the median and 99th percentile of the frame
// time (total_ms, total_p99_ms), the clusters deferred and turned away per frame (mean), and how
// many of the three tangibles were recognised in the first frame (recognised_first).
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "perception/pipeline.hpp"
#include "sim/simulator.hpp"

namespace {

using namespace flowput;

struct Fixture {
  sim::Simulator sim{sim::load_scenario(sim::resolve_scenario("cluttered_table"))};
  std::vector<BopFrame> frames;
  perception::ModelDatabase db;
  Fixture() {
    for (int i = 0; i < 40; ++i) frames.push_back(sim.frame(i));
    for (size_t k = 0; k < sim.object_models().size(); ++k)
      db.add(perception::ObjectModel(sim.scenario().objects[k].name, sim.object_models()[k]));
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

double quantile(std::vector<double> v, double q) {
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}
double median(std::vector<double> v) { return quantile(std::move(v), 0.5); }

void run_frames(benchmark::State& state, perception::Perception& p) {
  Fixture& fx = fixture();
  const perception::FrameResult first = p.process(fx.frames[0].depth, 0.0);  // recognise first: then every frame tracks three objects
  int recognised = 0;
  for (const auto& o : first.objects) recognised += o.status == perception::TrackStatus::recognised;
  std::vector<double> pre, trk, rec, total;
  double deferred = 0, turned_away = 0;
  size_t i = 1;
  double t = 1 / 30.0;
  for (auto _ : state) {
    const perception::FrameResult r = p.process(fx.frames[i].depth, t);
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
  state.counters["recognised_first"] = recognised;
}

void BM_PerceptionFrame(benchmark::State& state) {
  Fixture& fx = fixture();
  perception::Perception p(fx.db, fx.sim.depth_camera(), fx.sim.T_table_camera());
  run_frames(state, p);
}
BENCHMARK(BM_PerceptionFrame)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_PerceptionFramePerturbed(benchmark::State& state) {
  Fixture& fx = fixture();
  const float dz = static_cast<float>(state.range(0)) * 1e-6f;
  const float tilt = static_cast<float>(state.range(1)) * 1e-3f * static_cast<float>(M_PI / 180);
  const Pose T_given_true = make_pose(Eigen::AngleAxisf(tilt, Eigen::Vector3f::UnitX()).toRotationMatrix(), Eigen::Vector3f(0, 0, dz));
  perception::PipelineConfig cfg;
  cfg.table_model.enabled = state.range(2) != 0;
  perception::Perception p(fx.db, fx.sim.depth_camera(), T_given_true * fx.sim.T_table_camera(), cfg);
  run_frames(state, p);
}
BENCHMARK(BM_PerceptionFramePerturbed)
    ->ArgNames({"dz_um", "tilt_mdeg", "model"})
    ->Args({2000, 0, 1})
    ->Args({-2000, 0, 1})
    ->Args({0, 300, 1})
    ->Args({2000, 300, 1})
    ->Args({2000, 0, 0})
    ->Args({0, 300, 0})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
