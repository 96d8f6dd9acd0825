// A fingerprint of everything preprocess() outputs over many simulated frames: every height and
// label bit, every kept pixel, its table-frame point's bits and cluster, every cluster's pixels,
// points, bounds and border flag, and the removed counts. A speed change that claims to leave
// the outputs bit-identical is checked by running this before and after it: the printed hashes
// must be equal. A second hash per scenario covers attach_body_edges (body_edges.hpp) on the
// border clusters of the lean run, as the pipeline calls it: the bodies' pixels, points, bounds.
//
//   preprocess_fingerprint_bench [FRAMES]     (default 30 frames of each scenario)
//   preprocess_fingerprint_bench --times [FRAMES] [ROUNDS]   (default 39 frames, 20 rounds)
//
// --times prints no hashes: it runs cluttered_table's frames 1..FRAMES as the pipeline does
// (images off, one reused scratch) ROUNDS times and prints the medians of preprocess's three
// stage times (PreprocessResult::time_ms_height, _filter, _cluster) and of their sum.
//
// Scenarios: cluttered_table, occlusion_path, touch_targets, toy_car (each with the default
// config and with images off through one reused scratch, as the pipeline runs it), and
// cluttered_table with wider radii (neighbour 1.2 cm, connect 1.5 cm: search windows past 7 px).
#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "core/depth_cloud.hpp"
#include "perception/body_edges.hpp"
#include "perception/preprocess.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"

namespace {

using namespace flowput;

struct Hash {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a
  void bytes(const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  }
  template <class T>
  void value(const T& v) {
    bytes(&v, sizeof v);
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    value(v.size());
    if (!v.empty()) bytes(v.data(), v.size() * sizeof(T));
  }
};

void add(Hash& hs, const perception::PreprocessResult& r) {
  hs.vec(r.height.data);
  hs.vec(r.labels.data);
  hs.vec(r.above_pixels);
  for (const auto& p : r.above_points_table) hs.bytes(p.data(), 3 * sizeof(float));
  hs.vec(r.above_cluster);
  hs.value(r.clusters.size());
  for (const auto& c : r.clusters) {
    hs.vec(c.pixels);
    for (const auto& p : c.points_table) hs.bytes(p.data(), 3 * sizeof(float));
    hs.bytes(c.bounds_table.min.data(), 3 * sizeof(float));
    hs.bytes(c.bounds_table.max.data(), 3 * sizeof(float));
    hs.value(c.touches_border);
  }
  hs.value(r.table_pixels);
  hs.value(r.removed_isolated);
  hs.value(r.removed_small);
}

// The bodies after attach_body_edges (their pixels, points, bounds) and the pixels it added.
void add_bodies(Hash& hs, const std::vector<perception::Cluster>& bodies, int added) {
  hs.value(added);
  hs.value(bodies.size());
  for (const auto& c : bodies) {
    hs.vec(c.pixels);
    for (const auto& p : c.points_table) hs.bytes(p.data(), 3 * sizeof(float));
    hs.bytes(c.bounds_table.min.data(), 3 * sizeof(float));
    hs.bytes(c.bounds_table.max.data(), 3 * sizeof(float));
  }
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

int times(int frames, int rounds) {
  const sim::Simulator sim(sim::load_scenario(sim::resolve_scenario("cluttered_table")));
  const std::vector<Eigen::Vector3f> rays = pixel_rays(sim.depth_camera());
  perception::PreprocessConfig cfg;
  cfg.images = false;
  perception::PreprocessScratch scratch;
  std::vector<BopFrame> fs(static_cast<size_t>(frames));
  for (int i = 0; i < frames; ++i) sim.frame(i + 1, fs[static_cast<size_t>(i)]);
  const Pose T = sim.T_table_camera();
  std::vector<double> th, tf, tc, tt;
  for (int r = 0; r < rounds; ++r)
    for (const BopFrame& f : fs) {
      const perception::PreprocessResult res = perception::preprocess(f.depth, rays, T, cfg, scratch);
      th.push_back(res.time_ms_height), tf.push_back(res.time_ms_filter), tc.push_back(res.time_ms_cluster);
      tt.push_back(res.time_ms_height + res.time_ms_filter + res.time_ms_cluster);
    }
  std::printf("cluttered_table  %d frames x %d  median ms: height %.3f  filter %.3f  cluster %.3f  sum %.3f\n", frames, rounds,
              median(th), median(tf), median(tc), median(tt));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::strcmp(argv[1], "--times") == 0)
    return times(argc > 2 ? std::atoi(argv[2]) : 39, argc > 3 ? std::atoi(argv[3]) : 20);
  const int frames = argc > 1 ? std::atoi(argv[1]) : 30;
  struct Run {
    const char* scenario;
    bool wide;
  };
  const Run runs[] = {{"cluttered_table", false}, {"occlusion_path", false}, {"touch_targets", false}, {"toy_car", false}, {"cluttered_table", true}};
  Hash all, all_edges;
  for (const Run& run : runs) {
    const sim::Simulator sim(sim::load_scenario(sim::resolve_scenario(run.scenario)));
    const std::vector<Eigen::Vector3f> rays = pixel_rays(sim.depth_camera());
    perception::PreprocessConfig cfg;
    if (run.wide) cfg.neighbour_radius = 0.012f, cfg.connect_distance = 0.015f;
    perception::PreprocessConfig lean = cfg;
    lean.images = false;
    perception::PreprocessScratch scratch;
    Hash hs, he;
    perception::BodyEdgeScratch edge_scratch;
    size_t kept = 0, clusters = 0, edge_pixels = 0;
    BopFrame f;
    for (int i = 0; i < frames; ++i) {
      sim.frame(i, f);
      const Pose T = f.T_camera_world.inverse();
      const perception::PreprocessResult full = perception::preprocess(f.depth, rays, T, cfg);
      const perception::PreprocessResult fast = perception::preprocess(f.depth, rays, T, lean, scratch);
      add(hs, full);
      add(hs, fast);
      // The pipeline's step 4: the border clusters get their dropped rim pixels back.
      std::vector<perception::Cluster> bodies;
      for (const auto& c : fast.clusters)
        if (c.touches_border) bodies.push_back(c);
      const int added = perception::attach_body_edges(f.depth, rays, T, cfg.height_threshold, fast.above_pixels, bodies, {}, edge_scratch);
      add_bodies(he, bodies, added);
      edge_pixels += static_cast<size_t>(added);
      kept += full.above_pixels.size();
      clusters += full.clusters.size();
    }
    std::printf("%-16s %s  frames %d  kept %zu  clusters %zu  %016" PRIx64 "\n", run.scenario, run.wide ? "wide" : "    ", frames, kept,
                clusters, hs.h);
    all.value(hs.h);
    std::printf("%-16s %s  body edges  added %zu  %016" PRIx64 "\n", run.scenario, run.wide ? "wide" : "    ", edge_pixels, he.h);
    all_edges.value(he.h);
  }
  std::printf("all %016" PRIx64 "\n", all.h);
  std::printf("body edges %016" PRIx64 "\n", all_edges.h);
  return 0;
}
