// Layout benchmarks (issue 5, docs/LAYOUT.md): time for 12 elements, quality against exhaustive
// search, NLopt algorithms compared, stability over 300 noisy simulated frames, share of element
// area on clutter. Prints Markdown on stdout; pictures into OUT_DIR.
//   layout_bench time|quality|stability|clutter|slide|sight|sight_time|sight_first|all OUT_DIR [--quick]
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <optional>
#include <random>
#include <tuple>
#include <string>
#include <ctime>

#include "core/angles.hpp"
#include "layout/layout.hpp"
#include "layout/picture.hpp"
#include "layout/sight.hpp"
#include "map_edit.hpp"
#include "sim_maps.hpp"
#include "slide.hpp"
#include "user_view.hpp"
#include "layout/arm.hpp"
#include "surface/projectability.hpp"
#include "surface/table_map.hpp"

using namespace flowput;
using namespace flowput::layout;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {


// Thread CPU time: the machine these run on is shared (load ≫ cores), so wall time measures the
// neighbours. The layouts below get a generous wall budget so that load does not cut them short.
double cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}
constexpr double kBenchBudgetMs = 500;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}
double mean(const std::vector<double>& v) { return v.empty() ? 0 : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size()); }

// ---- random cluttered maps ----

struct RandomScene {
  surface::TableGrid g;
  cv::Mat1b P, obstacles;
  std::vector<Eigen::Vector2f> tangibles;  // centres
};

std::vector<cv::Point> rect_cells(const surface::TableGrid& g, Eigen::Vector2f c, float w, float h, float a) {
  std::vector<cv::Point> poly;
  for (const auto& p : RotatedRect{c, 0.5f * w, 0.5f * h, a}.corners()) {
    const Eigen::Vector2f q = g.to_cell(p);
    poly.emplace_back(static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y())));
  }
  return poly;
}

RandomScene random_scene(std::uint32_t seed, const surface::TableGrid& g, int tangibles) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> U(0, 1);
  RandomScene s;
  s.g = g;
  cv::Mat1b noise(g.rows, g.cols);
  cv::randu(noise, 0, 30);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 3);
  s.P = noise + 8;  // bare table: 8..~25 (wood grain)
  s.obstacles = cv::Mat1b(g.rows, g.cols, std::uint8_t{0});
  const float W = g.x_max() - g.x_min, H = g.y_max() - g.y_min;
  auto rnd_xy = [&](float margin) {
    return Eigen::Vector2f(g.x_min + margin + (W - 2 * margin) * U(rng), g.y_min + margin + (H - 2 * margin) * U(rng));
  };
  // Tangibles first (their centres), so that clutter can be placed around them.
  for (int k = 0; k < tangibles; ++k) s.tangibles.push_back(rnd_xy(0.15f));
  const int docs = 4 + static_cast<int>(U(rng) * 4);
  for (int k = 0; k < docs; ++k) {
    cv::Mat1b mask(g.rows, g.cols, std::uint8_t{0});
    cv::fillConvexPoly(mask, rect_cells(g, rnd_xy(0.0f), 0.12f + 0.18f * U(rng), 0.15f + 0.15f * U(rng), kPi * U(rng)), 255);
    cv::Mat1b text(g.rows, g.cols);
    cv::randu(text, 100, 256);  // printed matter: strong edges all over
    text.copyTo(s.P, mask);
  }
  for (int k = 0; k < 2; ++k)  // dark notebooks
    cv::fillConvexPoly(s.P, rect_cells(g, rnd_xy(0.0f), 0.10f + 0.10f * U(rng), 0.14f + 0.08f * U(rng), kPi * U(rng)), 255);
  for (const auto& c : s.tangibles) {
    cv::Mat1b m(g.rows, g.cols, std::uint8_t{0});
    cv::fillConvexPoly(m, rect_cells(g, c, 0.06f + 0.08f * U(rng), 0.06f + 0.06f * U(rng), kPi * U(rng)), 255);
    cv::Mat1b rim;
    cv::dilate(m, rim, cv::getStructuringElement(cv::MORPH_ELLIPSE, {7, 7}));
    s.P.setTo(255, rim);  // depth edge around it
    s.obstacles |= m;
  }
  return s;
}

Element photo(const std::string& id, Eigen::Vector2f anchor, float w = 0.10f, float h = 0.075f) {
  Element e;
  e.id = id;
  e.width = w;
  e.height = h;
  e.anchor = anchor;
  return e;
}

std::vector<Element> twelve(const RandomScene& s, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> U(-1, 1);
  std::vector<Element> es;
  for (int k = 0; k < 12; ++k) {
    const Eigen::Vector2f a = s.tangibles[static_cast<size_t>(k) % s.tangibles.size()] + 0.02f * Eigen::Vector2f(U(rng), U(rng));
    es.push_back(photo("e" + std::to_string(k), a, 0.08f + 0.02f * U(rng), 0.06f + 0.015f * U(rng)));
    es.back().priority = k % 3;
  }
  return es;
}

// ---- (1) time ----

void bench_time(int scenes) {
  const auto g = surface::TableGrid::covering(-0.8f, -0.5f, 0.8f, 0.5f);  // the whole 1.6 × 1.0 m table
  std::vector<double> t_first, t_update, t_map, evals, evals_update;
  int budget_hits = 0, infeasible = 0, hidden = 0;
  std::optional<CostMap> map_storage;
  for (int k = 0; k < scenes; ++k) {
    const RandomScene s = random_scene(1000 + k, g, 3);
    const auto es = twelve(s, 77 + k);
    const double m0 = cpu_ms();
    if (k == 0) map_storage.emplace(g, s.P, s.obstacles);
    else map_storage->assign(s.P, s.obstacles);  // a new map into the same buffers, as a running system would
    t_map.push_back(cpu_ms() - m0);
    const CostMap& map = *map_storage;
    LayoutConfig cfg;
    cfg.time_budget_ms = kBenchBudgetMs;
    Layout l(cfg);
    double c0 = cpu_ms();
    const LayoutResult r = l.update(map, es);
    t_first.push_back(cpu_ms() - c0);
    evals.push_back(r.evaluations);
    budget_hits += r.budget_exhausted;
    infeasible += r.status == LayoutStatus::infeasible;
    for (const auto& pe : r.elements) hidden += !pe.visible();
    for (int u = 0; u < 3; ++u) {
      c0 = cpu_ms();
      const LayoutResult r2 = l.update(map, es);
      t_update.push_back(cpu_ms() - c0);
      evals_update.push_back(r2.evaluations);
      budget_hits += r2.budget_exhausted;
    }
  }
  const double med = median(t_update), med_first = median(t_first);
  std::printf("### Time for 12 elements (§8.1)\n\n");
  std::printf("%d random cluttered maps of the whole 1.6 × 1.0 m table (800 × 500 cells), 3 tangibles, 12 elements of "
              "6–10 cm, default `LayoutConfig` (%s, sequential in %d orders for a first layout, %d starts × %d evaluations) but a %.0f ms wall budget so that the shared machine's "
              "load does not cut the work short; times are the thread's CPU time (the machine is shared with other jobs). The issue's target, 12 elements in at most 1.5 ms, is held against both rows.\n\n",
              scenes, to_string(LayoutConfig{}.algorithm), LayoutConfig{}.orders, LayoutConfig{}.starts, LayoutConfig{}.evals_per_start, kBenchBudgetMs);
  std::printf("| what | paper | FlowPut median [ms] | p90 [ms] | target |\n|---|---:|---:|---:|---|\n");
  std::printf("| update with history (the steady state: every later call) | 12 ms for 8 | %.2f | %.2f | ≤ 1.5 ms: %s |\n", med,
              percentile(t_update, 0.9), med <= 1.5 ? "met" : "NOT met");
  std::printf("| first layout (no history) | | %.2f | %.2f | ≤ 1.5 ms: %s |\n", med_first, percentile(t_first, 0.9),
              med_first <= 1.5 ? "met" : "NOT met");
  std::printf("| integral images of a new map (`CostMap::assign`) | | %.2f | %.2f | |\n\n", median(t_map), percentile(t_map, 0.9));
  std::printf("Cost evaluations (machine-independent): median %.0f per first layout, %.0f per update with history. Budget spent: %d of %d updates; layouts left infeasible: %d; "
              "elements hidden for lack of space: %d of %d.\n\n",
              median(evals), median(evals_update), budget_hits, scenes * 4, infeasible, hidden, scenes * 12);
}

// ---- (2) + (3) quality against exhaustive search, algorithms compared ----

struct Candidate {
  double f;
  ElementPose v;
};

// Every feasible pose of one element on the grid, its own cost (crossings with nothing placed).
std::vector<Candidate> grid_poses(const CostMap& map, const Element& e, const std::vector<Eigen::Vector2f>& anchors, const CostConfig& cc,
                                  float radius, float step, int n_s, int n_a) {
  std::vector<Candidate> out;
  const int n = static_cast<int>(radius / step);
  for (int j = -n; j <= n; ++j)
    for (int i = -n; i <= n; ++i)
      for (int si = 0; si < n_s; ++si)
        for (int ai = 0; ai < n_a; ++ai) {
          ElementPose v{e.anchor.x() + i * step, e.anchor.y() + j * step, e.s_min + (e.s_max - e.s_min) * si / (n_s - 1),
                        e.alpha_min + (e.alpha_max - e.alpha_min) * ai / (n_a - 1)};
          bool feasible = false;
          (void)anchors;
          const double f = total_cost(map, {e}, {v}, cc, &feasible);
          if (feasible) out.push_back({f, v});
        }
  std::sort(out.begin(), out.end(), [](const Candidate& a, const Candidate& b) { return a.f < b.f; });
  return out;
}

// Exhaustive optimum over the grid for one or two elements (two: branch and bound over the two
// sorted lists, exact on the grid because the pair's cost is at least the sum of the two own costs).
double exhaustive(const CostMap& map, const std::vector<Element>& es, const CostConfig& cc, float radius, float step, int n_s, int n_a) {
  std::vector<Eigen::Vector2f> anchors;
  for (const auto& e : es) anchors.push_back(e.anchor);
  // Each element's own cost includes passing near the other's anchor: evaluate with both present.
  std::vector<std::vector<Candidate>> lists;
  for (size_t k = 0; k < es.size(); ++k) {
    auto l = grid_poses(map, es[k], anchors, cc, radius, step, n_s, n_a);
    if (es.size() == 2) {  // add the anchor-crossing term of the other element's anchor
      for (auto& c : l) {
        std::vector<Element> two = es;
        std::vector<ElementPose> poses(2);
        poses[k] = c.v;
        // total_cost of the pair minus the other's term is not separable; recompute own cost with both anchors:
        const Eigen::Vector2f other = es[1 - k].anchor;
        if ((other - es[k].anchor).norm() > cc.anchor_radius && point_segment_distance(other, es[k].anchor, c.v.centre()) < cc.anchor_radius)
          c.f += cc.crossing_weight;
      }
      std::sort(l.begin(), l.end(), [](const Candidate& a, const Candidate& b) { return a.f < b.f; });
    }
    lists.push_back(std::move(l));
  }
  if (es.size() == 1) return lists[0].empty() ? 1e9 : lists[0][0].f;
  double best = 1e9;
  const auto& A = lists[0];
  const auto& B = lists[1];
  if (A.empty() || B.empty()) return best;
  for (const auto& a : A) {
    if (a.f + B[0].f >= best) break;
    const RotatedRect ra = element_rect(es[0], a.v, 0.5f * cc.min_gap);
    for (const auto& b : B) {
      if (a.f + b.f >= best) break;
      if (overlap_area(ra, element_rect(es[1], b.v, 0.5f * cc.min_gap)) > 0) continue;
      bool feasible = false;
      const double f = total_cost(map, es, {a.v, b.v}, cc, &feasible);
      if (feasible) best = std::min(best, f);
    }
  }
  return best;
}

struct Variant {
  std::string name;
  LayoutConfig cfg;
};

void bench_quality(int maps, const fs::path& out) {
  const auto g = surface::TableGrid::covering(-0.4f, -0.25f, 0.4f, 0.25f);  // 0.8 × 0.5 m: 400 × 250 cells
  std::vector<Variant> variants;
  for (Algorithm a : {Algorithm::praxis, Algorithm::praxis_reparam, Algorithm::bobyqa, Algorithm::cobyla, Algorithm::neldermead, Algorithm::sbplx}) {
    LayoutConfig c;
    c.algorithm = a;
    c.time_budget_ms = kBenchBudgetMs;
    variants.push_back({to_string(a), c});
  }
  {
    LayoutConfig c;
    c.time_budget_ms = kBenchBudgetMs;
    c.orders = 1;
    variants.push_back({std::string(to_string(c.algorithm)) + ", 1 order (priority order only)", c});
    c.orders = 3;
    variants.push_back({std::string(to_string(c.algorithm)) + ", 3 orders", c});
    c.orders = LayoutConfig{}.orders;
    c.evals_per_start = 80;
    variants.push_back({std::string(to_string(c.algorithm)) + ", 80 evaluations a start", c});
    c.evals_per_start = LayoutConfig{}.evals_per_start;
    c.starts = 2;
    variants.push_back({std::string(to_string(c.algorithm)) + ", 2 starts", c});
  }
  {
    LayoutConfig c;
    c.algorithm = Algorithm::praxis;
    c.free_spot_starts = false;
    c.time_budget_ms = kBenchBudgetMs;
    variants.push_back({"praxis, anchor start only (as the paper)", c});
  }
  const float radius = 0.14f, step = 0.004f;
  const int n_s = 5, n_a = 11;  // s in steps of 0.1, α in steps of 9° (odd: α = 0, the facing angle, is on the grid)
  struct Row {
    std::vector<double> gap1, gap2, t12, c12;
    int overlaps = 0, infeasible = 0;
  };
  std::vector<Row> rows(variants.size());
  double exh_time = 0;
  const CostConfig cc;
  for (int m = 0; m < maps; ++m) {
    const RandomScene s = random_scene(5000 + m, g, 1);
    const CostMap map(g, s.P, s.obstacles);
    // Layouts run on `map` (c_P banded for tall elements, CoverConfig); they are judged, and the
    // exhaustive search runs, on the exact row-by-row c_P, so the gap includes that approximation.
    const CostMap exact(g, s.P, s.obstacles, CoverConfig{1, 0.0f});
    const Eigen::Vector2f a = s.tangibles[0];
    const std::vector<Element> one{photo("a", a)};
    const std::vector<Element> two{photo("a", a + Eigen::Vector2f(-0.015f, 0)), photo("b", a + Eigen::Vector2f(0.015f, 0), 0.08f, 0.06f)};
    const double t0 = cpu_ms();
    const double e1 = exhaustive(exact, one, cc, radius, step, n_s, n_a);
    const double e2 = exhaustive(exact, two, cc, radius, step, n_s, n_a);
    exh_time += 1e-3 * (cpu_ms() - t0);
    for (size_t v = 0; v < variants.size(); ++v) {
      for (int n : {1, 2}) {
        const auto& es = n == 1 ? one : two;
        const LayoutResult r = place(map, es, variants[v].cfg);
        std::vector<ElementPose> poses;
        for (const auto& pe : r.elements) poses.push_back(pe.pose);
        bool feasible = false;
        const double f = total_cost(exact, es, poses, cc, &feasible);
        const double e = n == 1 ? e1 : e2;
        (n == 1 ? rows[v].gap1 : rows[v].gap2).push_back((f - e) / e);
        if (!feasible) ++rows[v].infeasible;
        for (size_t i = 0; i < es.size(); ++i)
          for (size_t j = i + 1; j < es.size(); ++j)
            if (overlap_area(element_rect(es[i], poses[i]), element_rect(es[j], poses[j])) > 0) ++rows[v].overlaps;
      }
      // 12 elements on the whole table for time and total cost.
      if (m < 20) {
        const auto gb = surface::TableGrid::covering(-0.8f, -0.5f, 0.8f, 0.5f);
        const RandomScene sb = random_scene(1000 + m, gb, 3);
        const CostMap mb(gb, sb.P, sb.obstacles);
        const auto es = twelve(sb, 77 + m);
        LayoutConfig c = variants[v].cfg;
        c.time_budget_ms = kBenchBudgetMs;
        const double c0 = cpu_ms();
        const LayoutResult r0 = place(mb, es, c);
        rows[v].t12.push_back(cpu_ms() - c0);
        // The total cost on the exact c_P (hidden elements, none so far on these maps, left out as in total_cost).
        const CostMap mb_exact(gb, sb.P, sb.obstacles, CoverConfig{1, 0.0f});
        std::vector<Element> vis;
        std::vector<ElementPose> vposes;
        for (size_t i = 0; i < es.size(); ++i)
          if (r0.elements[i].visible()) {
            vis.push_back(es[i]);
            vposes.push_back(r0.elements[i].pose);
          }
        rows[v].c12.push_back(total_cost(mb_exact, vis, vposes, cc));
      }
    }
    if (m == 0) {
      const LayoutResult r = place(map, two, LayoutConfig{});
      cv::imwrite((out / "layout_quality_example.png").string(), draw_layout(map, two, r, {2, true, {}}));
    }
  }
  std::printf("### Quality against exhaustive search (%d random cluttered maps)\n\n", maps);
  std::printf("Maps of 0.8 × 0.5 m (400 × 250 cells): bare table P ≈ 8–25, 4–7 printed documents (P 100–255), two dark "
              "notebooks (255), one tangible (obstacle, with a 255 depth-edge rim) carrying the anchor(s). Exhaustive search "
              "over x, y within ±%.0f cm of the anchor in %.0f mm steps, s ∈ [0.6, 1] in %d steps, α ∈ [−45°, 45°] in %d steps "
              "(%.0f s of CPU for all maps); for two elements a branch and bound over the two sorted candidate lists, exact on that "
              "grid. Gap = (ours − exhaustive) / exhaustive in total cost: negative where the continuous optimiser beats the "
              "grid. 12 elements: the time and total cost of a first layout on the whole table (20 maps).\n\n",
              100 * radius, 1000 * step, n_s, n_a, exh_time);
  std::printf("| algorithm | 1 element: mean gap | worst | 2 elements: mean gap | worst | overlaps | infeasible | 12 elements: median ms | mean total cost |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (size_t v = 0; v < variants.size(); ++v) {
    const Row& r = rows[v];
    std::printf("| %s%s | %+.2f %% | %+.1f %% | %+.2f %% | %+.1f %% | %d | %d | %.2f | %.3f |\n", variants[v].name.c_str(),
                variants[v].cfg.algorithm == LayoutConfig{}.algorithm && variants[v].name == to_string(variants[v].cfg.algorithm) ? " (default)" : "",
                100 * mean(r.gap1), 100 * *std::max_element(r.gap1.begin(), r.gap1.end()), 100 * mean(r.gap2),
                100 * *std::max_element(r.gap2.begin(), r.gap2.end()), r.overlaps, r.infeasible, median(r.t12), mean(r.c12));
  }
  const Row& d = rows[static_cast<size_t>(LayoutConfig{}.algorithm)];  // the first rows follow the enum's order
  const double avg = 0.5 * (mean(d.gap1) + mean(d.gap2));
  std::printf("\nDefault (%s): mean gap %.2f %% over 1 and 2 elements — target within 2 %%: %s; overlaps %d — target never: %s.\n\n",
              to_string(LayoutConfig{}.algorithm), 100 * avg, avg <= 0.02 ? "met" : "NOT met", d.overlaps, d.overlaps == 0 ? "met" : "NOT met");
}

// ---- (4) stability and (5) clutter on the simulated cluttered table ----

// `cluttered_table` without hands; variant > 0 moves the documents, the notebook, the keyboard,
// mug and pen to random places (3D clutter at least 12 cm from every tangible), tangibles stay.
sim::Scenario static_scene(int frames, bool noise, int variant = 0) {
  sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("cluttered_table"));
  sc.hands.clear();
  sc.frames = frames;
  sc.camera.noise.enabled = noise;
  if (variant > 0) {
    std::mt19937 rng(static_cast<std::uint32_t>(900 + variant));
    std::uniform_real_distribution<float> X(-0.5f, 0.5f), Y(-0.32f, 0.36f), A(-kPi, kPi);
    for (auto& it : sc.table.texture.items) {
      it.centre = {X(rng), Y(rng)};
      it.angle = A(rng);
    }
    for (auto& c : sc.clutter) {
      for (int tries = 0; tries < 100; ++tries) {
        const Eigen::Vector2f p(X(rng), Y(rng));
        bool ok = true;
        for (const auto& o : sc.objects) ok = ok && (p - o.pose.head<2>()).norm() > 0.12f + (c.model == "keyboard" ? 0.12f : 0.0f);
        if (ok) {
          c.pose = Eigen::Vector3f(p.x(), p.y(), 180.0f / kPi * A(rng));
          break;
        }
      }
    }
    sc.table.texture.seed = static_cast<std::uint64_t>(variant);
  }
  return sc;
}

// The §8.4 study: photos bound to landmarks on the relief map; plus labels for the car and the piece.
std::vector<Element> study_elements(const bench::SimTable& t) {
  std::vector<Element> es;
  const Eigen::Vector2f relief = t.object_xy[0], car = t.object_xy[1], piece = t.object_xy[2];
  const Eigen::Vector2f marks[] = {{-0.05f, 0.03f}, {0.04f, 0.03f}, {-0.02f, -0.03f}, {0.05f, -0.035f}, {0.0f, 0.0f}, {-0.06f, -0.02f}};
  for (int k = 0; k < 6; ++k) es.push_back(photo("photo" + std::to_string(k), relief + marks[k], 0.08f, 0.06f));
  es.push_back(photo("car", car, 0.09f, 0.05f));
  es.push_back(photo("piece", piece, 0.07f, 0.04f));
  for (size_t k = 0; k < es.size(); ++k) es[k].priority = static_cast<int>(es.size() - k);
  return es;
}

const surface::TableGrid kSimGrid = surface::TableGrid::covering(-0.6f, -0.4f, 0.6f, 0.45f);

// The surface module's projectability map of one simulated frame (§5.1).
cv::Mat1b surface_map(surface::TableMapper& mapper, surface::TableMap& tm, const BopFrame& f) {
  mapper.build(f.depth, f.rgb, f.ir, tm);
  return surface::compute_projectability(tm, {}).P;
}

void bench_stability(int frames, const fs::path& out) {
  const sim::Simulator clean(static_scene(1, false));
  const bench::SimTable t = bench::build_sim_table(clean, kSimGrid);
  const sim::Simulator noisy(static_scene(frames, true));
  surface::TableMapper mapper(kSimGrid, noisy.depth_camera(), noisy.T_table_camera());
  surface::TableMap tm;
  const auto es = study_elements(t);
  LayoutConfig cfg;
  cfg.time_budget_ms = kBenchBudgetMs;
  Layout layout(cfg);
  std::vector<ElementPose> prev, prev_raw;
  std::vector<double> path(es.size(), 0.0), max_dev(es.size(), 0.0), path_raw(es.size(), 0.0), times, p_change;
  std::vector<ElementPose> first;
  int moves = 0;
  BopFrame f;
  cv::Mat1b P_last, P_prev;
  LayoutResult last;
  const int raw_frames = std::min(frames, 60);
  for (int k = 0; k < frames; ++k) {
    noisy.frame(k, f);
    const cv::Mat1b P = surface_map(mapper, tm, f);
    if (!P_prev.empty()) p_change.push_back(cv::norm(P, P_prev, cv::NORM_L1) / static_cast<double>(P.total()));
    P_prev = P.clone();
    const CostMap map(kSimGrid, P, t.obstacles);
    const double c0 = cpu_ms();
    const LayoutResult r = layout.update(map, es);
    times.push_back(cpu_ms() - c0);
    if (k == 0)
      for (const auto& pe : r.elements) first.push_back(pe.pose);
    for (size_t i = 0; i < es.size(); ++i) {
      const ElementPose& v = r.elements[i].pose;
      if (k > 0) {
        path[i] += (v.centre() - prev[i].centre()).norm();
        moves += r.elements[i].moved;
      }
      max_dev[i] = std::max(max_dev[i], static_cast<double>((v.centre() - first[i].centre()).norm()));
    }
    prev.clear();
    for (const auto& pe : r.elements) prev.push_back(pe.pose);
    // For comparison: a fresh optimisation every frame (no history, so no hysteresis or smoothing).
    if (k < raw_frames) {
      LayoutConfig rc = cfg;
      const LayoutResult rr = place(map, es, rc);
      for (size_t i = 0; i < es.size() && k > 0; ++i) path_raw[i] += (rr.elements[i].pose.centre() - prev_raw[i].centre()).norm();
      prev_raw.clear();
      for (const auto& pe : rr.elements) prev_raw.push_back(pe.pose);
    }
    if (k == frames - 1) {
      P_last = P;
      last = r;
    }
  }
  const double worst = *std::max_element(path.begin(), path.end());
  std::printf("### Stability (§8.4): a static cluttered scene with camera noise, %d frames\n\n", frames);
  std::printf("`cluttered_table` without hands (three tangibles, keyboard, mug, pen, two documents, a notebook), Kinect v2 depth "
              "noise on; P of every frame from the surface module (`TableMapper` + `compute_projectability`, default "
              "configs) — the map changes by %.2f P units per cell from frame to frame on average. Obstacles: the tangibles' "
              "footprints from the simulator's ground truth. Eight elements: six photos bound to landmarks of the relief map "
              "as in the §8.4 study, a label each for the car and the piece; default `LayoutConfig`.\n\n",
              mean(p_change));
  std::printf("| what | FlowPut | target |\n|---|---:|---|\n");
  std::printf("| largest path of any element over all frames [mm] | %.3f | ≤ 1 mm: %s |\n", 1000 * worst, worst <= 0.001 ? "met" : "NOT met");
  std::printf("| largest distance of any element from where it first appeared [mm] | %.3f | |\n", 1000 * *std::max_element(max_dev.begin(), max_dev.end()));
  std::printf("| moves decided (target changed) | %d | |\n", moves);
  std::printf("| a fresh optimisation every frame instead (no history), first %d frames: largest path [mm] | %.1f | |\n", raw_frames,
              1000 * *std::max_element(path_raw.begin(), path_raw.end()));
  std::printf("| update time, median CPU [ms] | %.2f | |\n\n", median(times));
  PictureOptions po;
  po.pixels_per_cell = 1;
  po.outline = t.clutter;
  cv::imwrite((out / "layout_sim.png").string(), draw_layout(CostMap(kSimGrid, P_last, t.obstacles), es, last, po));
}

double clutter_share(const bench::SimTable& t, const std::vector<Element>& es, const std::vector<ElementPose>& poses, double* on_tangible,
                     double* overlap) {
  const CostMap cm(t.grid, cv::Mat1b(t.grid.rows, t.grid.cols, std::uint8_t{0}), t.clutter);
  const CostMap tm(t.grid, cv::Mat1b(t.grid.rows, t.grid.cols, std::uint8_t{0}), t.obstacles);
  double on = 0, area = 0, tang = 0, ov = 0;
  for (size_t i = 0; i < es.size(); ++i) {
    const RotatedRect r = element_rect(es[i], poses[i]);
    const Coverage c = cm.cover(r);
    on += c.obstacle_cells;
    area += c.area_cells;
    tang += tm.cover(r).obstacle_cells;
    for (size_t j = i + 1; j < es.size(); ++j) ov += overlap_area(r, element_rect(es[j], poses[j]));
  }
  *on_tangible = tang / area;
  *overlap = ov;
  return on / area;
}

void bench_clutter(const fs::path& out, int variants) {
  struct Acc {
    std::vector<double> share, tang, ov;
  };
  Acc acc[3];
  const char* names[3] = {"FlowPut (default config)", "static list (§8.4)", "no layout"};
  for (int var = 0; var < variants; ++var) {
    const sim::Simulator clean(static_scene(1, false, var));
    const bench::SimTable t = bench::build_sim_table(clean, kSimGrid);
    const auto es = study_elements(t);
    const BopFrame f = clean.frame(0);
    surface::TableMapper mapper(kSimGrid, clean.depth_camera(), clean.T_table_camera());
    surface::TableMap tm;
    const CostMap map(kSimGrid, surface_map(mapper, tm, f), t.obstacles);
    const LayoutResult ours = place(map, es);
    std::vector<ElementPose> p_ours, p_list, p_none;
    for (const auto& pe : ours.elements) p_ours.push_back(pe.pose);
    // §8.4's static condition: a list of the photos right of the relief map (two columns), the
    // other labels likewise right of their objects.
    const Eigen::Vector2f relief = t.object_xy[0];
    for (size_t k = 0; k < es.size(); ++k) {
      if (k < 6) {
        const float x = relief.x() + 0.079f + 0.02f + 0.04f + static_cast<float>(k % 2) * 0.09f;
        const float y = relief.y() + 0.05f - 0.03f - static_cast<float>(k / 2) * 0.07f;
        p_list.push_back({x, y, 1, 0});
      } else {
        p_list.push_back({es[k].anchor.x() + 0.09f + 0.5f * es[k].width, es[k].anchor.y(), 1, 0});
      }
      // No layout: each element where a naive system puts it, centred a fixed 8 cm east of its anchor.
      p_none.push_back({es[k].anchor.x() + 0.08f, es[k].anchor.y(), 1, 0});
    }
    const std::vector<ElementPose>* sets[3] = {&p_ours, &p_list, &p_none};
    for (int l = 0; l < 3; ++l) {
      double tang = 0, ov = 0;
      acc[l].share.push_back(clutter_share(t, es, *sets[l], &tang, &ov));
      acc[l].tang.push_back(tang);
      acc[l].ov.push_back(ov);
    }
    if (var == 1) {
      LayoutResult list_r = ours;
      for (size_t k = 0; k < es.size(); ++k) list_r.elements[k].pose = p_list[k];
      PictureOptions po;
      po.outline = t.clutter;
      cv::imwrite((out / "layout_static_list.png").string(), draw_layout(map, es, list_r, po));
      cv::imwrite((out / "layout_flowput.png").string(), draw_layout(map, es, ours, po));
    }
  }
  std::printf("### Against clutter: share of element area on clutter\n\n");
  std::printf("P from the surface module on the noise-free frame. The elements of the stability run on %d noise-free variants of the scene: the shipped `cluttered_table` and "
              "%d with documents, notebook, keyboard, mug and pen moved to random places (tangibles fixed). Clutter = the "
              "simulator's ground truth: the printed documents and the notebook (texture items) and the footprints of "
              "keyboard, mug and pen. The static list (§8.4's static condition): the six photos in a two-column list right "
              "of the relief map, each label 9 cm right of its object. No layout: every element centred 8 cm east of its "
              "anchor. Means over the variants (worst in brackets).\n\n",
              variants, variants - 1);
  std::printf("| layout | element area on clutter | on a tangible | overlap between elements [cm²] |\n|---|---:|---:|---:|\n");
  for (int l = 0; l < 3; ++l) {
    auto mx = [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); };
    std::printf("| %s | %.1f %% (%.1f %%) | %.1f %% (%.1f %%) | %.1f (%.1f) |\n", names[l], 100 * mean(acc[l].share), 100 * mx(acc[l].share),
                100 * mean(acc[l].tang), 100 * mx(acc[l].tang), 1e4 * mean(acc[l].ov), 1e4 * mx(acc[l].ov));
  }
  std::printf("\n");
}

// ---- (6) sight: elements where their viewer sees them, out of the projector's shadow ----

// Shares of an element's rectangle (kSightSamples² points) that the eye sees and that the
// projector lights, by ray casting through the height map (the reference, not the layout's masks).
// 20 × 20: a point is 0.25 % of the element, so the 95 % target is judged to a quarter of a
// percent (10 × 10 points, 1 % each, scored an element at the edge of a shadow 94 % or 96 % by
// where the grid of points happened to fall).
constexpr int kSightSamples = 20;
struct SightScore {
  double seen = 1, lit = 1;
};
SightScore sight_score(const surface::TableGrid& g, const cv::Mat1f& height, const Element& e, const ElementPose& v,
                       const Eigen::Vector3f& eye, const sim::Simulator& sim) {
  const Eigen::Vector3f projector = sim.T_table_projector().translation();
  const Pose T_projector_table = sim.T_table_projector().inverse();
  const CameraModel& pc = sim.projector_camera();
  auto in_image = [&](const Eigen::Vector2f& q) {  // the point is in the projector's image at all
    const auto uv = pc.project((T_projector_table * Eigen::Vector3f(q.x(), q.y(), 0.0f)).cast<double>());
    return uv && uv->x() >= -0.5 && uv->y() >= -0.5 && uv->x() <= pc.width - 0.5 && uv->y() <= pc.height - 0.5;
  };
  const auto corners = element_rect(e, v).corners();
  const Eigen::Vector2f o = corners[0], ex = corners[1] - corners[0], ey = corners[3] - corners[0];
  int seen = 0, lit = 0;
  for (int i = 0; i < kSightSamples; ++i)
    for (int j = 0; j < kSightSamples; ++j) {
      const Eigen::Vector2f q = o + (i + 0.5f) / kSightSamples * ex + (j + 0.5f) / kSightSamples * ey;
      seen += visible_from(g, height, q, eye);
      lit += in_image(q) && visible_from(g, height, q, projector);
    }
  const double n = kSightSamples * kSightSamples;
  return {seen / n, lit / n};
}

// A colour view as an OpenCV BGR image (for pictures).
cv::Mat3b to_bgr(const ColorImage& img) {
  cv::Mat3b m(img.height, img.width);
  for (int v = 0; v < img.height; ++v)
    for (int u = 0; u < img.width; ++u) {
      const Rgb8 c = img.data[static_cast<size_t>(v) * img.width + u];
      m(v, u) = cv::Vec3b(c.b, c.g, c.r);
    }
  return m;
}

// Outlines the rectangles in the eye's picture: green when at least 95 % seen, red otherwise.
void outline_in_view(cv::Mat3b& img, const bench::EyeCamera& eye, const std::vector<RotatedRect>& rects, const std::vector<double>& seen) {
  const Pose T_eye_table = eye.T_table_eye.inverse();
  for (size_t k = 0; k < rects.size(); ++k) {
    std::vector<cv::Point> poly;
    for (const auto& c : rects[k].corners())
      if (const auto px = eye.camera.project((T_eye_table * Eigen::Vector3f(c.x(), c.y(), 0.0f)).cast<double>()))
        poly.emplace_back(static_cast<int>(std::lround(px->x())), static_cast<int>(std::lround(px->y())));
    if (poly.size() == 4)
      cv::polylines(img, std::vector<std::vector<cv::Point>>{poly}, true, seen[k] >= 0.95 ? cv::Scalar(0, 200, 0) : cv::Scalar(0, 0, 255), 2);
  }
}

// Body masks of the simulator's hand model touching a point: the cells under its parts (their
// vertical projection, capsules of their radius), as the depth camera's border clusters would mark them.
cv::Mat1b hand_mask(const surface::TableGrid& g, const sim::HandPose& hand) {
  cv::Mat1b m(g.rows, g.cols, std::uint8_t{0});
  for (const sim::HandPart& p : sim::hand_parts(hand)) {
    const Eigen::Vector2f a = g.to_cell(p.p0.head<2>()), b = g.to_cell(p.p1.head<2>());
    cv::line(m, {static_cast<int>(a.x()), static_cast<int>(a.y())}, {static_cast<int>(b.x()), static_cast<int>(b.y())}, 255,
             std::max(1, static_cast<int>(2 * p.radius / g.cell)));
  }
  return m;
}

// The share of the rectangle (10 × 10 points) on non-zero cells of the mask.
double mask_share(const surface::TableGrid& g, const cv::Mat1b& mask, const RotatedRect& r) {
  const auto c = r.corners();
  int on = 0;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) {
      const Eigen::Vector2f q = g.to_cell(c[0] + (i + 0.5f) / 10 * (c[1] - c[0]) + (j + 0.5f) / 10 * (c[3] - c[0]));
      const int x = static_cast<int>(q.x()), y = static_cast<int>(q.y());
      on += x >= 0 && y >= 0 && x < g.cols && y < g.rows && mask(y, x) != 0;
    }
  return on / 100.0;
}

struct Movement {
  std::vector<double> path_mm_per_min, moves_per_min, rest_cover_s;
};

// 60 s of layout updates at 10 Hz with the simulator's hand touching elements briefly (0.3–0.6 s,
// a pass) and resting on the table among them (2–3 s), one every 2 s, seeded. Policies: 0 the
// lasting-cover rule (BodyCover), 1 the hand as an obstacle on every update, 2 the hand ignored.
// Scores: element path and decided moves per minute, and per rest the seconds elements spent
// with ≥ 10 % of their area under the resting hand.
void movement_run(const CostMap& map, const std::vector<Element>& es, const Viewer& viewer, std::uint32_t seed, Movement out[3]) {
  const surface::TableGrid& g = map.grid();
  LayoutConfig cfg;
  cfg.time_budget_ms = kBenchBudgetMs;
  for (int policy = 0; policy < 3; ++policy) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> U(0, 1);
    Layout layout(cfg);
    std::vector<ElementPose> prev;
    double path = 0, under_rest = 0;
    int moves = 0, rests = 0;
    cv::Mat1b mask;
    double event_end = 0;
    bool resting = false;
    const double dt = 0.1, T = 60;
    for (int k = 0; k * dt < T; ++k) {
      const double t = k * dt;
      if (t >= 1.0 && std::fmod(t, 2.0) < 1e-6) {  // a new hand event every 2 s
        const size_t target = static_cast<size_t>(U(rng) * static_cast<float>(es.size())) % es.size();
        const Eigen::Vector2f at = prev.empty() ? es[target].anchor : prev[target].centre();
        resting = U(rng) < 0.5f;
        const Eigen::Vector2f touch = resting ? at + 0.03f * Eigen::Vector2f(U(rng) - 0.5f, U(rng) - 0.5f) : at;
        mask = hand_mask(g, bench::touching_hand(touch, viewer));
        event_end = t + (resting ? 2.0 + U(rng) : 0.3 + 0.3 * U(rng));
        rests += resting;
      }
      if (t >= event_end) mask.release();
      LayoutResult r;
      if (policy == 0) {
        r = layout.update(map, es, {mask, t});
      } else if (policy == 1 && !mask.empty()) {
        r = layout.update(map.with_obstacles(mask), es);
      } else {
        r = layout.update(map, es);
      }
      for (size_t i = 0; i < r.elements.size(); ++i) {
        const PlacedElement& pe = r.elements[i];
        moves += pe.moved && !prev.empty();
        if (!prev.empty() && pe.visible()) path += (pe.pose.centre() - prev[i].centre()).norm();
        if (resting && !mask.empty() && pe.visible()) under_rest += mask_share(g, mask, element_rect(es[i], pe.pose)) >= 0.1 ? dt : 0.0;
      }
      prev.clear();
      for (const auto& pe : r.elements) prev.push_back(pe.pose);
    }
    out[policy].path_mm_per_min.push_back(1e3 * path * 60 / T);
    out[policy].moves_per_min.push_back(moves * 60 / T);
    out[policy].rest_cover_s.push_back(rests > 0 ? under_rest / rests : 0);
  }
}

// The viewer's and the projector's masks kept incrementally (HiddenMask) at cell_factor 1 and 2,
// timed per update kind (CPU, both masks together) and checked against hidden_from bit for bit.
struct SightMasks {
  HiddenMask viewer, projector, viewer2{coarse()}, projector2{coarse()};
  // [factor 1, 2][full, nothing changed, an object moved, the viewer moved]
  std::vector<double> ms[2][4];
  int maps = 0, identical = 0;
  static SightConfig coarse() {
    SightConfig c;
    c.cell_factor = 2;
    return c;
  }
  void check(const cv::Mat1f& height, const Eigen::Vector3f& eye, const Eigen::Vector3f& proj) {
    for (int k = 0; k < 2; ++k) {
      const SightConfig cfg = k ? coarse() : SightConfig{};
      const HiddenMask& v = k ? viewer2 : viewer;
      const HiddenMask& p = k ? projector2 : projector;
      ++maps;
      identical += cv::countNonZero(v.mask() != hidden_from(kSimGrid, height, eye, cfg)) == 0 &&
                   cv::countNonZero(p.mask() != hidden_from(kSimGrid, height, proj, cfg)) == 0;
    }
  }
  void step(int kind, const cv::Mat1f& height, const Eigen::Vector3f& eye, const Eigen::Vector3f& proj) {
    for (int k = 0; k < 2; ++k) {
      const double t0 = cpu_ms();
      (k ? viewer2 : viewer).update(kSimGrid, height, eye);
      (k ? projector2 : projector).update(kSimGrid, height, proj);
      if (kind >= 0) ms[k][kind].push_back(cpu_ms() - t0);
    }
    check(height, eye, proj);
  }
  // A new scene (everything redrawn), the same map again, the mug (or the first clutter object)
  // moved 5 cm, the viewer moved 10 cm, and back to the scene as it is (the masks the layout uses).
  void time(const cv::Mat1f& height, const Eigen::Vector3f& proj, const Eigen::Vector3f& eye, const sim::Scenario& sc) {
    step(maps == 0 ? -1 : 0, height, eye, proj);  // the very first call allocates: not timed
    step(1, height, eye, proj);
    Eigen::Vector2f at = sc.clutter.empty() ? Eigen::Vector2f::Zero() : Eigen::Vector2f(sc.clutter[0].pose.head<2>());
    for (const auto& c : sc.clutter)
      if (c.model.find("mug") != std::string::npos) at = c.pose.head<2>();
    const cv::Mat1f moved = move_object(kSimGrid, height, at, at + Eigen::Vector2f(0.05f, 0), 0.07f);
    step(2, moved, eye, proj);
    step(3, moved, eye + Eigen::Vector3f(0.1f, 0, 0), proj);  // the viewer's mask redrawn, the projector's unchanged
    step(-1, height, eye, proj);
  }
};

// One variant of the sight section: its noise-free scene, maps and twelve elements, with the
// new terms (the viewer's mask, the projector's reach, the arm) and without.
struct SightCase {
  std::unique_ptr<sim::Simulator> clean;
  bench::SimTable t;
  cv::Mat1f height;
  cv::Mat1b P, hidden, unlit, obstacles, P_lit;
  std::vector<Element> es, es_seeing;
  Viewer viewer;
  sim::Scenario sc;
  std::unique_ptr<CostMap> seeing;
};

// Variants 1.. are scenes and element sets made with seeds no layout setting was chosen on.
SightCase sight_case(int var, SightMasks& masks) {
  SightCase k;
  k.clean = std::make_unique<sim::Simulator>(static_scene(1, false, var + 1));
  const sim::Simulator& clean = *k.clean;
  k.t = bench::build_sim_table(clean, kSimGrid);
  const bench::SimTable& t = k.t;
  const BopFrame f = clean.frame(0);
  k.height = bench::height_map(f, clean.T_table_camera(), kSimGrid);
  surface::TableMapper mapper(kSimGrid, clean.depth_camera(), clean.T_table_camera());
  surface::TableMap tm;
  k.P = surface_map(mapper, tm, f);
  // Twelve elements: the study's eight, and labels for the mug, the keyboard, the pen and a document.
  std::vector<Element>& es = k.es;
  es = study_elements(t);
  k.sc = static_scene(1, false, var + 1);
  const sim::Scenario& sc = k.sc;
  for (const auto& c : sc.clutter) es.push_back(photo(c.model, c.pose.head<2>(), 0.07f, 0.04f));
  if (!sc.table.texture.items.empty()) es.push_back(photo("document", sc.table.texture.items[0].centre, 0.07f, 0.04f));
  k.viewer = seat(kSimGrid, "south");
  k.viewer.hand = var % 2 ? Hand::left : Hand::right;  // both hands over the variants
  const Eigen::Vector3f projector = clean.T_table_projector().translation();
  for (Element& e : es) {
    e.facing = facing_towards(e.anchor, k.viewer.eye);
    e.alpha_min = e.facing - kPi / 4, e.alpha_max = e.facing + kPi / 4;
  }
  // With the new terms: the viewer's mask, the projector's reach (its shadow and the table its
  // image does not cover) as obstacle and P = 255, the arm. The masks as a running system keeps
  // them (HiddenMask, one per source, across updates), each checked against the whole
  // recomputation (hidden_from) bit for bit.
  const cv::Mat1b outside = outside_projector(kSimGrid, clean.projector_camera(), clean.T_table_projector());
  masks.time(k.height, projector, k.viewer.eye, sc);
  k.hidden = masks.viewer.mask().clone();
  k.unlit = masks.projector.mask().clone();
  k.unlit.setTo(255, outside);
  k.obstacles = t.obstacles.clone(), k.P_lit = k.P.clone();
  k.obstacles.setTo(255, k.unlit);
  k.P_lit.setTo(255, k.unlit);
  k.seeing = std::make_unique<CostMap>(kSimGrid, k.P_lit, k.obstacles);
  k.seeing->set_hidden({k.hidden});
  k.seeing->set_viewers({k.viewer});
  k.es_seeing = es;
  for (Element& e : k.es_seeing) e.viewer = 0;
  return k;
}

// The sight section's first layouts and `updates` updates after each (with the new terms) only,
// `repeats` times over the variants: stable medians, and what callgrind profiles
// (`layout_bench sight_time`; `sight_first`: the first layouts alone).
void bench_sight_time(int variants, int repeats, int updates) {
  SightMasks masks;
  std::vector<SightCase> cases;
  for (int var = 0; var < variants; ++var) cases.push_back(sight_case(var, masks));
  LayoutConfig cfg;
  cfg.time_budget_ms = kBenchBudgetMs;
  std::vector<double> first, upd;
  int evals = 0, layouts = 0;
  for (int rep = 0; rep < repeats; ++rep)
    for (const SightCase& k : cases) {
      Layout layout(cfg);
      double c0 = cpu_ms();
      const LayoutResult r = layout.update(*k.seeing, k.es_seeing);
      first.push_back(cpu_ms() - c0);
      evals += r.evaluations, ++layouts;
      for (int u = 0; u < updates; ++u) {
        c0 = cpu_ms();
        layout.update(*k.seeing, k.es_seeing);
        upd.push_back(cpu_ms() - c0);
      }
    }
  if (upd.empty()) upd.push_back(0);
  std::printf("Sight layouts only (%d variants × %d): first layout median %.2f ms (p90 %.2f), update median %.2f ms (p90 %.2f); "
              "%.0f evaluations per first layout.\n\n",
              variants, repeats, median(first), percentile(first, 0.9), median(upd), percentile(upd, 0.9), static_cast<double>(evals) / layouts);
}

void bench_sight(const fs::path& out, int variants) {
  struct Acc {
    std::vector<double> seen, view_seen, lit, first_ms, update_ms, arm_cm2;
    int below = 0, view_below = 0, in_shadow = 0, shown = 0, hidden = 0, touches = 0, arm_hits = 0;
  };
  Acc acc[3];
  const char* names[3] = {"FlowPut, new terms on", "FlowPut without them", "static list (§8.4)"};
  SightMasks masks;
  // The rendered view from other seats (the new terms laid out for each): name, eye, counts.
  struct OtherSeat {
    Viewer viewer;
    int shown = 0, view_below = 0, ray_below = 0, hidden = 0;
    std::vector<double> view_seen;
  };
  std::vector<OtherSeat> others;
  {
    const Eigen::Vector2f c(0.5f * (kSimGrid.x_min + kSimGrid.x_max()), 0.5f * (kSimGrid.y_min + kSimGrid.y_max()));
    for (const char* name : {"east", "north", "west"}) others.push_back({seat(kSimGrid, name), 0, 0, 0, 0, {}});
    Viewer corner{"south-west corner, 40 cm up", {kSimGrid.x_min + 0.15f, kSimGrid.y_min - 0.3f, 0.40f}, Hand::left};
    Viewer high{"south, standing (70 cm up, 10 cm beyond the edge)", {c.x() + 0.1f, kSimGrid.y_min - 0.1f, 0.70f}, Hand::right};
    others.push_back({corner, 0, 0, 0, 0, {}});
    others.push_back({high, 0, 0, 0, 0, {}});
  }
  Movement mov[3];
  std::vector<cv::Mat3b> pictures;
  // Every first layout's placements, exactly (hex floats): variant, layout (0 new terms, 1 without),
  // id, status, x, y, s, α, weighted cost — to compare the layouts of two builds.
  FILE* placements = std::fopen((out / "layout_sight_placements.txt").string().c_str(), "w");
  if (!placements) {
    std::fprintf(stderr, "layout_bench sight: cannot write %s\n", (out / "layout_sight_placements.txt").string().c_str());
    return;
  }
  for (int var = 0; var < variants; ++var) {
    SightCase kase = sight_case(var, masks);
    sim::Simulator& clean = *kase.clean;
    const bench::SimTable& t = kase.t;
    const cv::Mat1f& height = kase.height;
    const cv::Mat1b &P = kase.P, &hidden = kase.hidden, &unlit = kase.unlit;
    const std::vector<Element>& es = kase.es;
    const std::vector<Element>& es_seeing = kase.es_seeing;
    const Viewer& viewer = kase.viewer;
    const CostMap& seeing = *kase.seeing;
    const CostMap blind(kSimGrid, P, t.obstacles);
    LayoutConfig cfg;
    cfg.time_budget_ms = kBenchBudgetMs;
    std::vector<std::vector<ElementPose>> poses(3);
    std::vector<std::vector<bool>> visible(3, std::vector<bool>(es.size(), true));
    for (int l = 0; l < 2; ++l) {
      Layout layout(cfg);
      const CostMap& map = l == 0 ? seeing : blind;
      const std::vector<Element>& set = l == 0 ? es_seeing : es;
      double c0 = cpu_ms();
      const LayoutResult r = layout.update(map, set);
      acc[l].first_ms.push_back(cpu_ms() - c0);
      for (int u = 0; u < 5; ++u) {  // updates with history on the same map
        c0 = cpu_ms();
        layout.update(map, set);
        acc[l].update_ms.push_back(cpu_ms() - c0);
      }
      for (size_t k = 0; k < r.elements.size(); ++k) {
        const PlacedElement& pe = r.elements[k];
        std::fprintf(placements, "%d %d %s %s %a %a %a %a %a\n", var, l, pe.id.c_str(), to_string(pe.status), static_cast<double>(pe.pose.x),
                     static_cast<double>(pe.pose.y), static_cast<double>(pe.pose.s), static_cast<double>(pe.pose.alpha), pe.costs.weighted);
        poses[static_cast<size_t>(l)].push_back(r.elements[k].pose);
        visible[static_cast<size_t>(l)][k] = r.elements[k].visible();
        acc[l].hidden += !r.elements[k].visible();
      }
      if (var == 0) {  // the first variant's two layouts, the hidden and unlit table outlined
        PictureOptions po;
        po.pixels_per_cell = 1;
        cv::Mat1b outline = hidden.clone();
        outline.setTo(255, unlit);
        po.outline = outline;
        cv::imwrite((out / (l == 0 ? "layout_sight.png" : "layout_sight_blind.png")).string(), draw_layout(map, set, r, po));
      }
    }
    // The static list: each label 9 cm right of its anchor, facing south.
    for (const Element& e : es) poses[2].push_back({e.anchor.x() + 0.09f + 0.5f * e.width, e.anchor.y(), 1, 0});
    // The user's view: the simulator renders the table from the viewer's eye with the elements projected.
    const bench::EyeCamera eye = bench::eye_camera(viewer.eye, {0.0f, 0.05f, 0.0f}, 640, 400, 80);
    const std::vector<Eigen::Vector2f> pxy = bench::projector_table_xy(clean);
    clean.set_projector_image(bench::projector_image(clean, pxy, {}));
    const ColorImage off = clean.view(eye.camera, eye.T_table_eye, 0);
    std::vector<cv::Mat3b> row;
    for (int l = 0; l < 3; ++l) {
      std::vector<RotatedRect> rects;
      std::vector<size_t> idx;
      for (size_t k = 0; k < es.size(); ++k)
        if (visible[static_cast<size_t>(l)][k]) {
          rects.push_back(element_rect(es[k], poses[static_cast<size_t>(l)][k]));
          idx.push_back(k);
        }
      clean.set_projector_image(bench::projector_image(clean, pxy, rects));
      const ColorImage on = clean.view(eye.camera, eye.T_table_eye, 0);
      const std::vector<double> in_view = bench::seen_in_view(eye, on, off, rects);
      if (var == 0) {
        cv::Mat3b pic = to_bgr(on);
        outline_in_view(pic, eye, rects, in_view);
        const char* plain[3] = {"FlowPut, new terms on", "FlowPut without them", "static list (paper 8.4)"};  // Hershey fonts are ASCII
        cv::putText(pic, plain[l], {10, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 2);
        row.push_back(pic);
      }
      for (size_t n = 0; n < idx.size(); ++n) {
        const size_t k = idx[n];
        const SightScore sc2 = sight_score(kSimGrid, height, es[k], poses[static_cast<size_t>(l)][k], viewer.eye, clean);
        acc[l].seen.push_back(sc2.seen);
        acc[l].view_seen.push_back(in_view[n]);
        acc[l].lit.push_back(sc2.lit);
        acc[l].below += sc2.seen < 0.95;
        acc[l].view_below += in_view[n] < 0.95;
        acc[l].in_shadow += sc2.lit < 0.95;
        ++acc[l].shown;
        // The simulator's hand touching this element: how much of the other shown elements it covers.
        const sim::HandPose hand = bench::touching_hand(touch_point(es[k], poses[static_cast<size_t>(l)][k]), viewer);
        double cm2 = 0;
        bool hit = false;
        for (size_t m = 0; m < idx.size(); ++m) {
          if (m == n) continue;
          const double share = bench::arm_cover_in_view(hand, viewer.eye, rects[m]);
          cm2 += 1e4 * share * 4 * rects[m].half_w * rects[m].half_h;
          hit = hit || share >= 0.1;
        }
        acc[l].arm_cm2.push_back(cm2);
        acc[l].arm_hits += hit;
        ++acc[l].touches;
      }
    }
    if (var == 0) {
      cv::Mat3b both;
      cv::hconcat(row, both);
      cv::imwrite((out / "layout_view.png").string(), both);
    }
    // The same scene laid out for each of the other seats and rendered from its eye.
    for (OtherSeat& o : others) {
      const cv::Mat1b hid = hidden_from(kSimGrid, height, o.viewer.eye);
      CostMap seat_map(kSimGrid, kase.P_lit, kase.obstacles);
      seat_map.set_hidden({hid});
      seat_map.set_viewers({o.viewer});
      std::vector<Element> set = es_seeing;
      for (Element& e : set) {
        e.facing = facing_towards(e.anchor, o.viewer.eye);
        e.alpha_min = e.facing - kPi / 4, e.alpha_max = e.facing + kPi / 4;
      }
      Layout layout(cfg);
      const LayoutResult r = layout.update(seat_map, set);
      std::vector<RotatedRect> rects;
      std::vector<size_t> idx;
      for (size_t k = 0; k < set.size(); ++k) {
        if (!r.elements[k].visible()) {
          ++o.hidden;
          continue;
        }
        rects.push_back(element_rect(set[k], r.elements[k].pose));
        idx.push_back(k);
      }
      const Eigen::Vector3f target(0.5f * (kSimGrid.x_min + kSimGrid.x_max()), 0.5f * (kSimGrid.y_min + kSimGrid.y_max()), 0.0f);
      const bench::EyeCamera oeye = bench::eye_camera(o.viewer.eye, target, 640, 400, 110);
      clean.set_projector_image(bench::projector_image(clean, pxy, {}));
      const ColorImage ooff = clean.view(oeye.camera, oeye.T_table_eye, 0);
      clean.set_projector_image(bench::projector_image(clean, pxy, rects));
      const ColorImage oon = clean.view(oeye.camera, oeye.T_table_eye, 0);
      const std::vector<double> seen = bench::seen_in_view(oeye, oon, ooff, rects);
      const std::vector<int> pixels = bench::pixels_in_view(oeye, rects);
      for (size_t n = 0; n < idx.size(); ++n) {
        if (pixels[n] < 20) continue;  // out of the eye's picture: not scored
        ++o.shown;
        o.view_seen.push_back(seen[n]);
        o.view_below += seen[n] < 0.95;
        o.ray_below += sight_score(kSimGrid, height, set[idx[n]], r.elements[idx[n]].pose, o.viewer.eye, clean).seen < 0.95;
      }
      if (var == 0 && &o == &others.front()) {
        cv::Mat3b pic = to_bgr(oon);
        outline_in_view(pic, oeye, rects, seen);
        cv::putText(pic, "FlowPut, new terms on: from the east seat", {10, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 2);
        cv::imwrite((out / "layout_view_east.png").string(), pic);
      }
    }
    Movement m[3];
    movement_run(seeing, es_seeing, viewer, 4000u + static_cast<std::uint32_t>(var), m);
    for (int p = 0; p < 3; ++p) {
      mov[p].path_mm_per_min.insert(mov[p].path_mm_per_min.end(), m[p].path_mm_per_min.begin(), m[p].path_mm_per_min.end());
      mov[p].moves_per_min.insert(mov[p].moves_per_min.end(), m[p].moves_per_min.begin(), m[p].moves_per_min.end());
      mov[p].rest_cover_s.insert(mov[p].rest_cover_s.end(), m[p].rest_cover_s.begin(), m[p].rest_cover_s.end());
    }
  }
  std::fclose(placements);
  std::printf("### Sight: seen from the user's seat, lit by the projector, clear of the arm\n\n");
  std::printf("%d noise-free variants of `cluttered_table` (documents, notebook, keyboard, mug and pen moved by seeds 901..%d, "
              "none of which a layout setting was chosen on); twelve elements: the stability run's eight, and labels for the "
              "mug (9.5 cm tall), the keyboard, the pen and a document, each facing the viewer. Viewer: the south seat, "
              "eye 45 cm above the table 25 cm beyond the map's south edge, right-handed in the first, third, … variant and "
              "left-handed in the others; the projector: the simulator's. *New terms*: the viewer's sight (c_vis), the "
              "projector's shadow as obstacle, the arm (c_arm). **In the view**: the simulator renders the table from the eye "
              "(`Simulator::view`, 640 × 400, 80°) with the elements projected white by its projector, and once with nothing "
              "projected; an element's pixel is seen when it is lit in the view (brighter by > 40 in R+G+B), so an object in "
              "front of it or the projector's shadow both hide it. *Ray cast*: 20 × 20 points of every element traced to the "
              "eye and to the projector through the frame's height map. **Arm**: the simulator's own hand model "
              "(`sim::hand_parts`: finger, palm, forearm, upper arm) touching each element's centre from the viewer's shoulder; "
              "the area of the *other* elements whose line of sight to the eye it crosses.\n\n",
              variants, 900 + variants);
  std::printf("| layout | < 95 %% seen in the view | mean seen in the view | < 95 %% seen, ray cast | worst seen, ray cast | < 95 %% lit | hidden | arm over others per touch [cm²] | touches covering ≥ 10 %% of another | first layout [ms] | update [ms] |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (int l = 0; l < 3; ++l) {
    const Acc& a = acc[l];
    const double worst_seen = *std::min_element(a.seen.begin(), a.seen.end());
    std::printf("| %s | %d of %d | %.1f %% | %d | %.0f %% | %d | %d | %.1f | %d of %d | %s | %s |\n", names[l], a.view_below, a.shown,
                100 * mean(a.view_seen), a.below, 100 * worst_seen, a.in_shadow, a.hidden, mean(a.arm_cm2), a.arm_hits, a.touches,
                a.first_ms.empty() ? "" : std::to_string(median(a.first_ms)).substr(0, 4).c_str(),
                a.update_ms.empty() ? "" : std::to_string(median(a.update_ms)).substr(0, 4).c_str());
  }
  const Acc& a = acc[0];
  std::printf("\nTargets: every shown element ≥ 95 %% seen by its viewer (ray cast): %s; none outside the projector's reach "
              "(its shadow or beyond its image): %s; first layout of 12 ≤ 1.5 ms (median %.2f, p90 %.2f): %s; update ≤ 0.5 ms "
              "(median %.2f, p90 %.2f): %s.\n\n",
              a.below == 0 ? "met" : "NOT met", a.in_shadow == 0 ? "met" : "NOT met", median(a.first_ms), percentile(a.first_ms, 0.9),
              median(a.first_ms) <= 1.5 ? "met" : "NOT met", median(a.update_ms), percentile(a.update_ms, 0.9),
              median(a.update_ms) <= 0.5 ? "met" : "NOT met");
  std::printf("**From other seats** (the same %d scenes and elements, the new terms laid out for that viewer, elements "
              "facing them; rendered from their eye at 110° so the whole table is in the picture; an element with fewer than 20 "
              "pixels in the picture is not scored):\n\n", variants);
  std::printf("| viewer | eye [m] | < 95 %% seen in the view | mean seen in the view | < 95 %% seen, ray cast | hidden |\n|---|---|---:|---:|---:|---:|\n");
  for (const OtherSeat& o : others)
    std::printf("| %s | (%.2f, %.2f, %.2f) | %d of %d | %.1f %% | %d | %d |\n", o.viewer.name.c_str(), o.viewer.eye.x(), o.viewer.eye.y(),
                o.viewer.eye.z(), o.view_below, o.shown, 100 * mean(o.view_seen), o.ray_below, o.hidden);
  std::printf("\n");
  std::printf("**The sight masks** (the viewer's and the projector's together, `HiddenMask` kept across updates; median CPU "
              "per update; per variant: the new scene, the same map again, the mug moved 5 cm, then the viewer moved 10 cm). "
              "Identical to the whole recomputation (`hidden_from`) in %d of %d masks pairs.\n\n",
              masks.identical, masks.maps);
  std::printf("| cells | new scene (all redrawn) [ms] | nothing changed [ms] | an object moved [ms] | the viewer moved [ms] |\n|---|---:|---:|---:|---:|\n");
  for (int k = 0; k < 2; ++k)
    std::printf("| %s | %.2f | %.2f | %.2f | %.2f |\n", k ? "`cell_factor` 2 (4 mm, about the server's grid)" : "2 mm (the map's own)",
                median(masks.ms[k][0]), median(masks.ms[k][1]), median(masks.ms[k][2]), median(masks.ms[k][3]));
  std::printf("\n");
  std::printf("**Element movement with a hand on the table** (the new-terms map and elements of each variant; 60 s of "
              "updates at 10 Hz; every 2 s the simulator's hand either touches an element for 0.3–0.6 s or rests 2–3 s "
              "among them; its body mask is the vertical footprint of `sim::hand_parts`; seeds 4000.., means over the "
              "variants). The static list never moves (0 in every column) and never leaves a hand.\n\n");
  std::printf("| hands | element path [mm/min] | moves decided [1/min] | element-seconds under a resting hand, per rest |\n|---|---:|---:|---:|\n");
  const char* pol[3] = {"lasting cover (`BodyCover`, 1 s)", "the hand an obstacle on every update", "hands ignored (P kept under them)"};
  for (int p = 0; p < 3; ++p)
    std::printf("| %s | %.0f | %.1f | %.2f |\n", pol[p], mean(mov[p].path_mm_per_min), mean(mov[p].moves_per_min), mean(mov[p].rest_cover_s));
  std::printf("\n![the user's view](img/layout_view.png)\n\n"
              "*The first variant from the south seat (the simulator's render): new terms, without them, the static list. "
              "Outlines where each element is laid out: green when at least 95 %% of it is seen in the view, red otherwise.*\n\n"
              "![sight](img/layout_sight.png) ![blind](img/layout_sight_blind.png)\n\n"
              "*The same two layouts on the map: with the viewer (south, bottom of the picture) and the projector; right: "
              "without. White outlines: the table hidden from the viewer, in the projector's shadow or beyond its image (the bands at the north and south edges, P = 255).*\n\n");
}

// ---- interference, second half: a document slid under a projected element ----

void bench_slide(const fs::path& out) {
  const double t0 = cpu_ms();
  const bench::SlideResult r = bench::run_slide({});
  const double t1 = cpu_ms();
  cv::imwrite((out / "layout_slide.png").string(), r.picture, {cv::IMWRITE_PNG_COMPRESSION, 9});
  std::printf("### Interference (§5.1.5): a document slid under a projected element\n\n");
  std::printf("The simulator's white table; a photo (12 × 9 cm, anchored at the table origin) and a label (8 × 4 cm, "
              "22 cm away) projected where the layout puts them — the colour camera sees them, the IR image does not. "
              "An A5 document slides in from the east at 10 cm/s (a `path` on the texture item) until it lies under the "
              "photo's anchor. Every frame (30 Hz): table map → `ProjectabilityCache` (projected mask from the "
              "projector image) → `Layout::update` (default config, 500 ms wall budget) → the projector image. "
              "Ground truth: the document's pose and its own texture from the simulator; \"under\" = ink of it (IR "
              "reflectance < 128) lies under the photo as projected in that frame (1 mm raster). %d frames, %.0f ms CPU in all.\n\n",
              120, t1 - t0);
  std::printf("| what | FlowPut | target |\n|---|---:|---|\n");
  std::printf("| first half: element path while nothing changes (projection on, %d frames) [mm] | %.3f | 0 (no jump): %s |\n",
              r.frames_before, r.still_path_mm, r.still_path_mm < 1.0 ? "met" : "not met");
  std::printf("| mean cached P under the photo before the document arrives | %.1f | |\n", r.p_under_before);
  std::printf("| frame ink first lies under the projected photo | %d | |\n", r.first_under);
  std::printf("| mean cached P over the projected photo ∩ the printed part, that frame | %.1f | |\n", r.p_doc_when_under);
  std::printf("| N: longest run of consecutive frames with ink under the projected photo | %d | ≤ 5: %s |\n", r.longest_under,
              r.first_under >= 0 && r.longest_under <= 5 ? "met" : "not met");
  std::printf("| frames with ink under it in all (the document keeps sliding: each intrusion is one run) | %d | |\n", r.frames_under);
  std::printf("| moves of the photo decided | %d | |\n", r.moves);
  std::printf("| ink under the photo at the end [cm²] | %.1f | 0 |\n", r.final_overlap_cm2);
  std::printf("| path of the label (far from the document) over the run [mm] | %.3f | 0 |\n\n", r.label_path_mm);
  std::printf("![slide](img/layout_slide.png)\n\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: layout_bench time|quality|stability|clutter|slide|sight|sight_time|sight_first|all OUT_DIR [--quick]\n");
    return 2;
  }
  const std::string what = argv[1];
  const fs::path out = argv[2];
  const bool quick = argc > 3 && std::string(argv[3]) == "--quick";
  fs::create_directories(out);
  if (what == "time" || what == "all") bench_time(quick ? 10 : 50);
  if (what == "quality" || what == "all") bench_quality(quick ? 8 : 50, out);
  if (what == "stability" || what == "all") bench_stability(quick ? 30 : 300, out);
  if (what == "clutter" || what == "all") bench_clutter(out, quick ? 3 : 10);
  if (what == "slide" || what == "all") bench_slide(out);
  if (what == "sight" || what == "all") bench_sight(out, quick ? 3 : 10);
  if (what == "sight_time") bench_sight_time(quick ? 3 : 10, quick ? 1 : 5, 5);
  if (what == "sight_first") bench_sight_time(quick ? 3 : 10, 1, 0);
  return 0;
}
