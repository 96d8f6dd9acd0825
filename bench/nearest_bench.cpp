// The nearest model sample of a scene point, three ways (issue 3: "k-d tree (nanoflann) or a
// precomputed distance field around the model; measure which is faster"), on cluttered_table's
// three tangibles, with the query points ICP sees: points on the model's surface with 1.5 mm of
// noise along the normal (Kinect v2 at 1 m) and a fifth of them 3–10 mm off (hands, occluders,
// a bad prediction).
//   KdTree      ObjectModel::nearest: nanoflann, exact.
//   GridWalk    ObjectModel::nearest_fast: the sample stored for the point's 2 mm cell (a
//               discretised closest-point field), then a walk over neighbouring samples to the
//               nearest (exact or one beside it).
//   GridSample  ObjectModel::grid_sample: the cell's sample alone (what tracking's ICP uses).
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
  std::vector<perception::ObjectModel> models;
  std::vector<std::vector<Eigen::Vector3f>> queries;  // per model, object frame
  Fixture() {
    const sim::Simulator sim(sim::load_scenario(sim::resolve_scenario("cluttered_table")));
    std::mt19937 rng(7);
    std::normal_distribution<float> noise(0.0f, 0.0015f);
    std::uniform_real_distribution<float> off(0.003f, 0.010f);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    for (size_t k = 0; k < sim.object_models().size(); ++k) {
      models.emplace_back(sim.scenario().objects[k].name, sim.object_models()[k]);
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
      for (const auto& p : queries[k]) benchmark::DoNotOptimize(models[k].nearest_fast(p));  // build the grids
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
void accuracy(benchmark::State& state, Lookup lookup) {
  Fixture& fx = fixture();
  std::vector<float> dr;
  double excess = 0;
  size_t n = 0;
  for (size_t k = 0; k < fx.models.size(); ++k)
    for (const auto& p : fx.queries[k]) {
      const perception::NearestResult exact = fx.models[k].nearest(p);
      const int i = lookup(fx.models[k], p);
      if (i < 0) continue;
      dr.push_back(std::abs(residual(fx.models[k], i, p) - residual(fx.models[k], exact.index, p)) * 1e3f);
      excess += ((p - fx.models[k].tracking().points[static_cast<size_t>(i)]).norm() - exact.distance) * 1e3;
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
void run(benchmark::State& state, Lookup lookup) {
  Fixture& fx = fixture();
  size_t queries = 0;
  for (auto _ : state)
    for (size_t k = 0; k < fx.models.size(); ++k) {
      for (const auto& p : fx.queries[k]) benchmark::DoNotOptimize(lookup(fx.models[k], p));
      queries += fx.queries[k].size();
    }
  state.counters["ns_per_query"] =
      benchmark::Counter(static_cast<double>(queries), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_KdTree(benchmark::State& state) {
  run(state, [](const perception::ObjectModel& m, const Eigen::Vector3f& p) { return m.nearest(p).index; });
}
void BM_GridWalk(benchmark::State& state) {
  run(state, [](const perception::ObjectModel& m, const Eigen::Vector3f& p) { return m.nearest_fast(p).index; });
  accuracy(state, [](const perception::ObjectModel& m, const Eigen::Vector3f& p) { return m.nearest_fast(p).index; });
}
void BM_GridSample(benchmark::State& state) {
  run(state, [](const perception::ObjectModel& m, const Eigen::Vector3f& p) { return m.grid_sample(p); });
  // Memory of the grids (ObjectModelConfig defaults: 2 mm cells, 12 mm margin): one
  // int32 a cell, and 8 neighbours a sample for the walk.
  double bytes = 0;
  for (const auto& m : fixture().models) {
    const Eigen::Vector3f e = m.bounds().size().array() + 2 * 0.012f;
    bytes += 4.0 * std::ceil(e.x() / 0.002f) * std::ceil(e.y() / 0.002f) * std::ceil(e.z() / 0.002f) + 32.0 * static_cast<double>(m.tracking().size());
  }
  state.counters["grids_MB_all_models"] = bytes / 1e6;
  accuracy(state, [](const perception::ObjectModel& m, const Eigen::Vector3f& p) { return m.grid_sample(p); });
}
BENCHMARK(BM_KdTree)->Unit(benchmark::kMicrosecond)->MinTime(0.5);
BENCHMARK(BM_GridWalk)->Unit(benchmark::kMicrosecond)->MinTime(0.5);
BENCHMARK(BM_GridSample)->Unit(benchmark::kMicrosecond)->MinTime(0.5);

}  // namespace

BENCHMARK_MAIN();
