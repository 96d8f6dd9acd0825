// The free-spot scan against brute force: free_spots() scans lazily (the inner 5/6 of the disc
// first, a partial sort, a bound from c_pos on what is not yet scanned) and keeps its scan for one
// update while the placed elements change; the reference scores every candidate of the whole disc
// afresh, its P and obstacle sums added cell by cell (no integral images), adds the penalty to
// the blocked and the taken ones, sorts them all and picks the starts greedily. The header's
// claim is that both give the same starts, so they are compared exactly.
#include "layout/free_spots.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace flowput::layout::detail {
namespace {

struct Cand {
  double score;
  Eigen::Vector2f c;
  int order;
};

// Scores every candidate of the disc as the header defines it (no viewer, no docking).
std::vector<ElementPose> brute_free_spots(const CostMap& map, const Element& e, const CostConfig& cc,
                                          const std::vector<Shown>& placed, double penalty, float s, float radius,
                                          float search_step, int count) {
  const surface::TableGrid& g = map.grid();
  const float a = std::clamp(e.facing, e.alpha_min, e.alpha_max);
  const float w = e.width * s, h = e.height * s;
  const float bx = 0.5f * (w * std::abs(std::cos(a)) + h * std::abs(std::sin(a)));
  const float by = 0.5f * (w * std::abs(std::sin(a)) + h * std::abs(std::cos(a)));
  const float step = std::max({search_step, 0.25f * std::min(w, h), g.cell});
  const int n = static_cast<int>(radius / step);
  const float hw = 0.5f * w + 0.5f * cc.min_gap, hh = 0.5f * h + 0.5f * cc.min_gap;
  std::vector<Cand> all;
  int order = 0;
  for (int j = -n; j <= n; ++j)
    for (int i = -n; i <= n; ++i) {
      if (i * i + j * j > n * n) continue;
      const Eigen::Vector2f c(e.anchor.x() + step * static_cast<float>(i), e.anchor.y() + step * static_cast<float>(j));
      const float dx = c.x() - e.anchor.x(), dy = c.y() - e.anchor.y();
      const int c0 = static_cast<int>(std::floor((c.x() - bx - g.x_min) / g.cell));
      const int c1 = static_cast<int>(std::ceil((c.x() + bx - g.x_min) / g.cell));
      const int r0 = static_cast<int>(std::floor((g.y_max() - c.y() - by) / g.cell));
      const int r1 = static_cast<int>(std::ceil((g.y_max() - c.y() + by) / g.cell));
      const int o = order++;
      const double cells = static_cast<double>(std::max(0, c1 - c0)) * std::max(0, r1 - r0);
      if (cells <= 0) continue;
      double p_sum = 0, outside = 0;
      bool on_obstacle = false;
      for (int r = r0; r < r1; ++r)
        for (int col = c0; col < c1; ++col) {
          if (r < 0 || col < 0 || r >= g.rows || col >= g.cols) {
            outside += 1;
            continue;
          }
          p_sum += map.P()(r, col);
          on_obstacle = on_obstacle || map.obstacles()(r, col) != 0;
        }
      p_sum += 255.0 * outside;
      double score = e.w_P * p_sum / (255.0 * cells) + e.w_pos * std::min(1.0, static_cast<double>(std::sqrt(dx * dx + dy * dy)) / cc.distance_norm);
      bool taken = false;
      for (const Shown& sh : placed) taken = taken || rects_intersect(RotatedRect{c, hw, hh, a}, sh.grown);
      // One penalty for being blocked (on an obstacle or off the map) or taken by a placed one.
      if (on_obstacle || outside > 0 || taken) score += penalty;
      all.push_back({score, c, o});
    }
  std::sort(all.begin(), all.end(), [](const Cand& x, const Cand& y) { return x.score < y.score || (x.score == y.score && x.order < y.order); });
  std::vector<ElementPose> out;
  for (const Cand& cd : all) {
    if (static_cast<int>(out.size()) >= count) break;
    bool near = false;
    for (const ElementPose& q : out) near = near || (q.centre() - cd.c).norm() < 2.5f * step;
    if (near) continue;
    const ElementPose v{cd.c.x(), cd.c.y(), s, a};
    bool overlaps = false;
    for (const Shown& sh : placed) overlaps = overlaps || overlap_area(element_rect(e, v, 0.5f * cc.min_gap), sh.grown) > 0;
    if (!overlaps) out.push_back(v);
  }
  return out;
}

TEST(FreeSpots, LazyCachedScanGivesTheStartsOfTheWholeDiscScoredAfresh) {
  const surface::TableGrid g = surface::TableGrid::covering(-0.4f, -0.25f, 0.4f, 0.25f);  // 2 mm cells
  const CostConfig cc;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> ux(-0.38f, 0.38f), uy(-0.23f, 0.23f), usize(0.03f, 0.14f), ua(-0.6f, 0.6f);
  int compared = 0, with_taken = 0;
  for (int trial = 0; trial < 12; ++trial) {
    // A smooth P with sharp patches and a few obstacle boxes.
    cv::Mat1b P(g.rows, g.cols), obs(g.rows, g.cols, std::uint8_t{0});
    const float fx = 5 + trial, fy = 3 + trial % 4;
    for (int r = 0; r < g.rows; ++r)
      for (int c = 0; c < g.cols; ++c)
        P(r, c) = static_cast<std::uint8_t>(120 + 100 * std::sin(fx * c / g.cols + trial) * std::cos(fy * r / g.rows));
    for (int k = 0; k < 6; ++k) {
      const Eigen::Vector2f q = g.to_cell({ux(rng), uy(rng)});
      const cv::Rect box(static_cast<int>(q.x()), static_cast<int>(q.y()), 10 + 5 * k, 8 + 3 * k);
      (k % 2 ? P : obs)(box & cv::Rect(0, 0, g.cols, g.rows)) = k % 2 ? 250 : 255;
    }
    const CostMap map(g, P, obs);
    std::vector<Element> es(5);
    std::vector<Eigen::Vector2f> anchors;
    for (size_t i = 0; i < es.size(); ++i) {
      es[i].id = "e" + std::to_string(i);
      es[i].width = usize(rng);
      es[i].height = usize(rng);
      es[i].anchor = {ux(rng), uy(rng)};
      es[i].facing = ua(rng);
      es[i].alpha_min = -0.4f;  // the facing clamped into its bounds
      es[i].alpha_max = 0.4f;
      anchors.push_back(es[i].anchor);
    }
    const Element& e = es[0];
    // Placed sets that change between calls, as the orders of one update do; the element's
    // scans are kept across them (SpotCache), at two scales.
    SpotCache cache;
    for (int round = 0; round < 4; ++round) {
      std::vector<Shown> placed;
      for (size_t i = 1; i < es.size(); ++i)
        if ((round + i) % 3 != 0) {
          // Near the element's anchor, so that some of its best spots are taken.
          const float px = e.anchor.x() + 0.6f * (ux(rng) * 0.25f), py = e.anchor.y() + 0.6f * (uy(rng) * 0.25f);
          placed.push_back(make_shown(map, es[i], {px, py, 1.0f, 0.0f}, cc));
        }
      for (const float s : {1.0f, 0.6f})
        for (const int count : {1, 3, 6}) {
          Problem p = scoring_problem(map, e, cc, placed, anchors);
          p.penalty = 20;
          bool contested = false;
          p.contested = &contested;
          p.spots = &cache;
          const std::vector<ElementPose> got = free_spots(p, s, 0.25f, 0.01f, count);
          const std::vector<ElementPose> want = brute_free_spots(map, e, cc, placed, p.penalty, s, 0.25f, 0.01f, count);
          ASSERT_EQ(got.size(), want.size()) << "trial " << trial << " round " << round << " s " << s << " count " << count;
          for (size_t k = 0; k < got.size(); ++k) {
            EXPECT_EQ(got[k].x, want[k].x) << "trial " << trial << " start " << k;
            EXPECT_EQ(got[k].y, want[k].y) << "trial " << trial << " start " << k;
            EXPECT_EQ(got[k].s, want[k].s);
            EXPECT_EQ(got[k].alpha, want[k].alpha);
          }
          ++compared;
          with_taken += contested;
        }
    }
  }
  EXPECT_EQ(compared, 12 * 4 * 2 * 3);
  EXPECT_GT(with_taken, 10);  // the placed elements did take best spots (the case the lazy walk defers)
}

}  // namespace
}  // namespace flowput::layout::detail
