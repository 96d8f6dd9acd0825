// Surface timings (§8.1) on a simulated cluttered_table frame, and the interference numbers
// (§5.1.5) from the simulator.
//   surface_bench [google benchmark flags]     the timings
//   surface_bench --interference DIR           frames to notice a document under projection, and
//                                              pictures: DIR/interference.md, DIR/*.png
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "sim/scenario.hpp"
#include "sim/simulator.hpp"
#include "surface/map_image.hpp"
#include "surface/max_space.hpp"
#include "surface/projectability_cache.hpp"

using namespace flowput;
using namespace flowput::surface;

namespace {

struct Cluttered {
  sim::Simulator sim{sim::load_scenario(sim::resolve_scenario("cluttered_table"))};
  BopFrame frame = sim.frame(0);
  TableMapper mapper{TableGrid{}, sim.depth_camera(), sim.T_table_camera()};
  TableMap map = mapper.build(frame.depth, frame.rgb, frame.ir);
  ProjectabilityMap p = compute_projectability(map, {});
  std::vector<std::vector<Eigen::Vector2f>> footprints;  // the tangibles' top-view boxes
  Cluttered() {
    const auto st = sim.state_at(0);
    for (size_t k = 0; k < sim.object_models().size(); ++k) {
      const auto b = sim.object_models()[k].bounds();
      std::vector<Eigen::Vector2f> f;
      for (const auto& q : {Eigen::Vector2f(b.min.x(), b.min.y()), Eigen::Vector2f(b.max.x(), b.min.y()),
                            Eigen::Vector2f(b.max.x(), b.max.y()), Eigen::Vector2f(b.min.x(), b.max.y())})
        f.push_back((st.T_table_object[k] * Eigen::Vector3f(q.x(), q.y(), 0)).head<2>());
      footprints.push_back(f);
    }
  }
};
Cluttered& cluttered() {
  static Cluttered c;
  return c;
}

void BM_TableMap(benchmark::State& s) {
  Cluttered& c = cluttered();
  TableMap m;
  for (auto _ : s) {
    c.mapper.build(c.frame.depth, c.frame.rgb, c.frame.ir, m);
    benchmark::DoNotOptimize(m.height.data);
  }
}
BENCHMARK(BM_TableMap)->Unit(benchmark::kMillisecond);

void BM_Projectability(benchmark::State& s) {
  Cluttered& c = cluttered();
  ProjectabilityMap p;
  for (auto _ : s) {
    compute_projectability(c.map, {}, {}, p);
    benchmark::DoNotOptimize(p.P.data);
  }
}
BENCHMARK(BM_Projectability)->Unit(benchmark::kMillisecond);

void BM_TableMapAndProjectability(benchmark::State& s) {
  Cluttered& c = cluttered();
  TableMap m;
  ProjectabilityMap p;
  for (auto _ : s) {
    c.mapper.build(c.frame.depth, c.frame.rgb, c.frame.ir, m);
    compute_projectability(m, {}, {}, p);
    benchmark::DoNotOptimize(p.P.data);
  }
}
BENCHMARK(BM_TableMapAndProjectability)->Unit(benchmark::kMillisecond);

void BM_CacheUpdate(benchmark::State& s) {
  Cluttered& c = cluttered();
  ProjectabilityCache cache;
  cache.update(c.map, {});
  // A third of the table projected on (a band across the middle).
  cv::Mat1b projected = cv::Mat1b::zeros(c.map.grid.rows, c.map.grid.cols);
  projected(cv::Rect(0, c.map.grid.rows / 3, c.map.grid.cols, c.map.grid.rows / 3)).setTo(255);
  for (auto _ : s) benchmark::DoNotOptimize(cache.update(c.map, projected).P.data);
}
BENCHMARK(BM_CacheUpdate)->Unit(benchmark::kMillisecond);

void BM_MaxSpaceTwoObjects(benchmark::State& s) {
  Cluttered& c = cluttered();
  MaxSpace a, b;  // relief map and car: the two of §8.1's measurement
  for (auto _ : s) {
    benchmark::DoNotOptimize(a.update(c.p, c.footprints[0]).area_m2);
    benchmark::DoNotOptimize(b.update(c.p, c.footprints[1]).area_m2);
  }
}
BENCHMARK(BM_MaxSpaceTwoObjects)->Unit(benchmark::kMillisecond);

// ---- interference ----
const char* kWhite = "name: white\nframes: 40\ntable: {size: [1.6, 1.0], base: white}\n";
const char* kDoc =
    "name: white_document\nframes: 40\ntable:\n  size: [1.6, 1.0]\n  base: white\n  items:\n"
    "    - {kind: document, centre: [0.12, -0.02], angle_deg: 0, size: [0.148, 0.21]}\n";
constexpr float kPanel[4] = {-0.02f, -0.15f, 0.26f, 0.11f};

ColorImage panel_image(const sim::Simulator& s) {
  const CameraModel& pc = s.projector_camera();
  const Pose& T = s.T_table_projector();
  ColorImage img(pc.width, pc.height, Rgb8{0, 0, 0});
  for (int v = 0; v < pc.height; ++v)
    for (int u = 0; u < pc.width; ++u) {
      const Eigen::Vector3f d = T.linear() * pc.pixel_ray(u, v).cast<float>(), o = T.translation();
      if (d.z() >= 0) continue;
      const Eigen::Vector3f p = o + d * (-o.z() / d.z());
      if (p.x() < kPanel[0] || p.x() > kPanel[2] || p.y() < kPanel[1] || p.y() > kPanel[3]) continue;
      const bool bar = std::fmod(p.y() - kPanel[1], 0.008f) < 0.004f && p.x() < 0.2f;
      const bool red = p.x() > 0.2f && p.y() < 0.0f;
      img.at(u, v) = red ? Rgb8{255, 30, 30} : bar ? Rgb8{20, 20, 20} : Rgb8{230, 230, 230};
    }
  return img;
}

double mean_over(const cv::Mat1b& P, const TableGrid& g, float x0, float y0, float x1, float y1) {
  double sum = 0;
  int n = 0;
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      const Eigen::Vector2f p = g.centre(c, r);
      if (p.x() < x0 || p.x() > x1 || p.y() < y0 || p.y() > y1) continue;
      sum += P(r, c), ++n;
    }
  return n ? sum / n : 0;
}

int run_interference(const std::string& dir) {
  sim::Simulator before(sim::parse_scenario(kWhite, "white")), after(sim::parse_scenario(kDoc, "white_document"));
  const TableGrid grid = TableGrid::covering(-0.1f, -0.25f, 0.35f, 0.2f);
  TableMapper mapper(grid, before.depth_camera(), before.T_table_camera());
  auto map = [&](const sim::Simulator& s, int k) {
    const BopFrame f = s.frame(k);
    return mapper.build(f.depth, f.rgb, f.ir);
  };
  const ColorImage panel = panel_image(before);
  const cv::Mat1b mask = projector_footprint(grid, before.projector_camera(), before.T_table_projector(), panel);
  const float px0 = kPanel[0] + 0.02f, py0 = kPanel[1] + 0.02f, px1 = kPanel[2] - 0.02f, py1 = kPanel[3] - 0.02f;
  const float dx0 = 0.066f, dx1 = 0.174f, dy0 = -0.105f, dy1 = 0.065f;  // the document's printed part
  ProjectabilityCache cache;
  // Copies: the cache's map reuses its buffers on the next update.
  const cv::Mat1b clean_P = cache.update(map(before, 0), {}).P.clone();
  before.set_projector_image(panel);
  after.set_projector_image(panel);
  // (a) projected content on the white table, frames 1..10.
  double fresh_sum = 0, cached_sum = 0, clean_mean = mean_over(clean_P, grid, px0, py0, px1, py1);
  int stale_a = 0;
  TableMap shown;
  cv::Mat1b fresh_P, cached_P, noticed_P, stale;
  for (int k = 1; k <= 10; ++k) {
    shown = map(before, k);
    fresh_P = compute_projectability(shown, {}).P;
    cached_P = cache.update(shown, mask).P.clone();
    fresh_sum += mean_over(fresh_P, grid, px0, py0, px1, py1);
    cached_sum += mean_over(cached_P, grid, px0, py0, px1, py1);
    stale_a = std::max(stale_a, cache.stats().stale);
  }
  // (b) the document appears at frame 11 under the panel.
  int noticed = -1;
  double doc_before = mean_over(cache.map().P, grid, dx0, dy0, dx1, dy1), doc_after = 0;
  for (int k = 11; k <= 20; ++k) {
    const ProjectabilityMap& p = cache.update(map(after, k), mask);
    const double m = mean_over(p.P, grid, dx0, dy0, dx1, dy1);
    if (noticed < 0 && m > 100) noticed = k - 11 + 1, doc_after = m, noticed_P = p.P.clone(), stale = cache.stale().clone();
  }
  const int stale_b = cache.stats().stale;
  cv::imwrite(dir + "/surface_interference.png",
              panel_sheet({{"1 clean P, nothing projected", heat_map(clean_P)},
                           {"2 colour map, panel projected", color_image(shown)},
                           {"3 P afresh: chases its tail", heat_map(fresh_P)},
                           {"4 P from the cache", heat_map(cached_P)},
                           {"5 document put under: cache P", heat_map(noticed_P.empty() ? cache.map().P : noticed_P)},
                           {"6 stale: IR changed", heat_map(stale.empty() ? cache.stale() : stale)}},
                          3, 300));
  std::ofstream md(dir + "/interference.md");
  char buf[2048];
  std::snprintf(buf, sizeof buf,
                "| measurement (simulator, white table, a projected UI panel of 28 × 26 cm) | value |\n|---|---|\n"
                "| mean P under the panel, nothing projected | %.1f |\n"
                "| mean P under the panel, map computed afresh while projecting (10 frames) | %.1f |\n"
                "| mean P under the panel, cached map while projecting (10 frames) | %.1f |\n"
                "| cells turned stale while projecting on the unchanged table | %d |\n"
                "| mean P over a document's printed part, before it appears | %.1f |\n"
                "| frames from the document's appearance until P there > 100 (target ≤ 2) | %d (P %.1f) |\n"
                "| cells stale (IR stand-in) after it appeared | %d |\n",
                clean_mean, fresh_sum / 10, cached_sum / 10, stale_a, doc_before, noticed, doc_after, stale_b);
  md << buf;
  std::printf("%s", buf);
  return noticed > 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  // One core, as the module runs (pure computation, no threads of its own): OpenCV's thread
  // pool would otherwise spread Sobel and morphology over the shared machine's cores.
  cv::setNumThreads(1);
  if (argc == 3 && std::strcmp(argv[1], "--interference") == 0) return run_interference(argv[2]);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
