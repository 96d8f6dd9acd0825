// The nearest model sample of a scene point, three ways (issue 3: "k-d tree (nanoflann) or a
// precomputed distance field around the model; measure which is faster"), on cluttered_table's
// three tangibles, with the query points ICP sees: points on the model's surface with 1.5 mm of
// noise along the normal (Kinect v2 at 1 m) and a fifth of them 3–10 mm off (hands, occluders,
// a bad prediction).
//   KdTree      ObjectModel::nearest: nanoflann, exact.
//   GridExact   ObjectModel::nearest_fast as built (ObjectModelConfig::exact_shell 5 mm): within
//               the shell, the nearest of the cell's candidate samples (exact); farther out, the
//               walk below.
//   GridWalk    nearest_fast with exact_shell = 0 (no candidate lists): the sample stored for
//               the point's 2 mm cell (a discretised closest-point field), then a walk over
//               neighbouring samples to the nearest (exact or one beside it).
//   GridSample  ObjectModel::grid_sample: the cell's sample alone (IcpConfig::grid_correspondences).
// Counters: ns per query; for the two grid ways, the point-to-plane residual's difference from
// the exact nearest sample's (mean and 99th percentile, mm) and the distance's excess (mean, mm).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "perception/object_model.hpp"
#include "sim/simulator.hpp"

namespace {

using namespace flowput;

struct Fixture {
  std::vector<perception::ObjectModel> models, walk_models;  // default config; exact_shell = 0
  std::vector<std::vector<Eigen::Vector3f>> queries;  // per model, object frame
  Fixture() {
    const sim::Simulator sim(sim::load_scenario(sim::resolve_scenario("cluttered_table")));
    std::mt19937 rng(7);
    std::normal_distribution<float> noise(0.0f, 0.0015f);
    std::uniform_real_distribution<float> off(0.003f, 0.010f);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    for (size_t k = 0; k < sim.object_models().size(); ++k) {
      models.emplace_back(sim.scenario().objects[k].name, sim.object_models()[k]);
      perception::ObjectModelConfig walk;
      walk.exact_shell = 0;
      walk_models.emplace_back(sim.scenario().objects[k].name, sim.object_models()[k], walk);
      const PointSet& cloud = models.back().tracking();
      std::uniform_int_distribution<size_t> pick(0, cloud.size() - 1);
      std::vector<Eigen::Vector3f> q;
      for (int i = 0; i < 4000; ++i) {
        const size_t s = pick(rng);
        const float d = u01(rng) < 0.2f ? off(rng) : noise(rng);
        // Off the sample in the tangent plane too (a scene point is not on a sample).
        const Eigen::Vector3f t = cloud.normals[s].unitOrthogonal() * (u01(rng) - 0.5f) * 0.002f;
        q.push_back(cloud.points[s] + d * cloud.normals[s] + t);
      }
      queries.push_back(std::move(q));
    }
    for (size_t k = 0; k < models.size(); ++k)
      for (const auto& p : queries[k]) {  // build the grids
        benchmark::DoNotOptimize(models[k].nearest_fast(p));
        benchmark::DoNotOptimize(walk_models[k].nearest_fast(p));
      }
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

float residual(const perception::ObjectModel& m, int index, const Eigen::Vector3f& p) {
  const auto i = static_cast<size_t>(index);
  return (p - m.tracking().points[i]).dot(m.tracking().normals[i]);
}

// Accuracy of a grid way against the exact nearest sample, as counters.
template <class Lookup>
void accuracy(benchmark::State& state, Lookup lookup, bool walk = false) {
  Fixture& fx = fixture();
  const auto& models = walk ? fx.walk_models : fx.models;
  std::vector<float> dr;
  double excess = 0;
  size_t n = 0;
  for (size_t k = 0; k < fx.models.size(); ++k)
    for (const auto& p : fx.queries[k]) {
      const perception::NearestResult exact = models[k].nearest(p);
      const int i = lookup(models[k], p);
      if (i < 0) continue;
      dr.push_back(std::abs(residual(models[k], i, p) - residual(models[k], exact.index, p)) * 1e3f);
      excess += ((p - models[k].tracking().points[static_cast<size_t>(i)]).norm() - exact.distance) * 1e3;
      ++n;
    }
  double mean = 0;
  for (float v : dr) mean += v;
  std::nth_element(dr.begin(), dr.begin() + static_cast<std::ptrdiff_t>(dr.size() * 99 / 100), dr.end());
  state.counters["residual_diff_mean_mm"] = mean / static_cast<double>(std::max<size_t>(1, dr.size()));
  state.counters["residual_diff_p99_mm"] = dr[dr.size() * 99 / 100];
  state.counters["distance_excess_mean_mm"] = excess / static_cast<double>(std::max<size_t>(1, n));
}

template <class Lookup>
void run(benchmark::State& state, Lookup lookup, bool walk = false) {
  Fixture& fx = fixture();
  const auto& models = walk ? fx.walk_models : fx.models;
  size_t queries = 0;
  for (auto _ : state)
    for (size_t k = 0; k < models.size(); ++k) {
      for (const auto& p : fx.queries[k]) benchmark::DoNotOptimize(lookup(models[k], p));
      queries += fx.queries[k].size();
    }
  state.counters["ns_per_query"] =
      benchmark::Counter(static_cast<double>(queries), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_KdTree(benchmark::State& state) {
  run(state, [](const perception::ObjectModel& m, const Eigen::Vector3f& p) { return m.nearest(p).index; });
}
void BM_GridExact(benchmark::State& state) {
  run(state, [](const perception::ObjectModel& m, const Eigen::Vector3f& p) { return m.nearest_fast(p).index; });
  accuracy(state, [](const perception::ObjectModel& m, const Eigen::Vector3f& p) { return m.nearest_fast(p).index; });
  size_t exact = 0, n = 0;
  for (size_t k = 0; k < fixture().models.size(); ++k)
    for (const auto& p : fixture().queries[k]) exact += fixture().models[k].nearest_fast(p).exact, ++n;
  state.counters["exact_share"] = static_cast<double>(exact) / static_cast<double>(n);
}
void BM_GridWalk(benchmark::State& state) {
  run(state, [](const perception::ObjectModel& m, const Eigen::Vector3f& p) { return m.nearest_fast(p).index; }, true);
  accuracy(state, [](const perception::ObjectModel& m, const Eigen::Vector3f& p) { return m.nearest_fast(p).index; }, true);
}
void BM_GridSample(benchmark::State& state) {
  run(state, [](const perception::ObjectModel& m, const Eigen::Vector3f& p) { return m.grid_sample(p); });
  // Memory of the grids: one int32 a 2 mm cell (12 mm margin), 8 neighbours a sample for the walk;
  // with the candidate lists (GridExact's) and without (exact_shell = 0).
  double bytes = 0, walk_bytes = 0;
  for (const auto& m : fixture().models) bytes += static_cast<double>(m.grid_bytes());
  for (const auto& m : fixture().walk_models) walk_bytes += static_cast<double>(m.grid_bytes());
  state.counters["grids_MB_all_models"] = bytes / 1e6;
  state.counters["grids_MB_without_lists"] = walk_bytes / 1e6;
  accuracy(state, [](const perception::ObjectModel& m, const Eigen::Vector3f& p) { return m.grid_sample(p); });
}
BENCHMARK(BM_KdTree)->Unit(benchmark::kMicrosecond)->MinTime(0.5);
BENCHMARK(BM_GridExact)->Unit(benchmark::kMicrosecond)->MinTime(0.5);
BENCHMARK(BM_GridWalk)->Unit(benchmark::kMicrosecond)->MinTime(0.5);
BENCHMARK(BM_GridSample)->Unit(benchmark::kMicrosecond)->MinTime(0.5);

}  // namespace

BENCHMARK_MAIN();
