// The optimiser's behaviour on synthetic maps: free spots, bounds, pinning, overlaps, bad maps,
// rejection, determinism, the shrink/hide rule, hysteresis.
#include <gtest/gtest.h>

#include <numbers>
#include <opencv2/imgproc.hpp>
#include <random>

#include "core/angles.hpp"
#include "core/error.hpp"
#include "layout/layout.hpp"

namespace flowput::layout {
namespace {


surface::TableGrid grid() { return surface::TableGrid::covering(-0.4f, -0.25f, 0.4f, 0.25f); }  // 400 x 250 cells

// Cells of a table-frame rectangle [x0, x1] × [y0, y1].
cv::Rect cells(const surface::TableGrid& g, float x0, float y0, float x1, float y1) {
  const Eigen::Vector2f a = g.to_cell({x0, y1}), b = g.to_cell({x1, y0});
  return cv::Rect(cv::Point(static_cast<int>(a.x()), static_cast<int>(a.y())), cv::Point(static_cast<int>(b.x()), static_cast<int>(b.y())));
}

Element photo(const std::string& id, Eigen::Vector2f anchor, int priority = 0) {
  Element e;
  e.id = id;
  e.width = 0.10f;
  e.height = 0.075f;
  e.anchor = anchor;
  e.priority = priority;
  return e;
}

LayoutConfig roomy() {
  LayoutConfig c;
  c.time_budget_ms = 10000;  // tests must not depend on the machine's speed
  c.smoothing = 1.0;
  return c;
}

bool all_apart(const LayoutResult& r, const std::vector<Element>& es, const CostConfig& cc) {
  for (size_t i = 0; i < es.size(); ++i)
    for (size_t j = i + 1; j < es.size(); ++j) {
      if (!r.elements[i].visible() || !r.elements[j].visible()) continue;
      if (overlap_area(element_rect(es[i], r.elements[i].pose, 0.5f * cc.min_gap), element_rect(es[j], r.elements[j].pose, 0.5f * cc.min_gap)) > 0)
        return false;
    }
  return true;
}

TEST(Layout, GoesToTheFreeSpotBesideItsAnchor) {
  // Bad surface (P = 230) everywhere but a free patch of 14 × 11 cm just east of a tangible
  // (6 × 6 cm obstacle at the origin, the anchor on it) and a large free area 30 cm west.
  const auto g = grid();
  cv::Mat1b P(g.rows, g.cols, std::uint8_t{230}), obs(g.rows, g.cols, std::uint8_t{0});
  P(cells(g, 0.035f, -0.055f, 0.175f, 0.055f)) = 0;
  P(cells(g, -0.39f, -0.2f, -0.25f, 0.2f)) = 0;
  obs(cells(g, -0.03f, -0.03f, 0.03f, 0.03f)) = 255;
  const CostMap map(g, P, obs);
  const std::vector<Element> es{photo("a", {0, 0})};
  for (Algorithm a : {Algorithm::praxis, Algorithm::praxis_reparam, Algorithm::bobyqa, Algorithm::cobyla, Algorithm::sbplx}) {
    LayoutConfig cfg = roomy();
    cfg.algorithm = a;
    const LayoutResult r = place(map, es, cfg);
    const PlacedElement& pe = r.elements[0];
    EXPECT_EQ(pe.status, ElementStatus::placed) << to_string(a);
    EXPECT_TRUE(pe.costs.feasible()) << to_string(a);
    // Inside the free patch: mean P under 5 % of the bad value (a few boundary cells at most).
    EXPECT_LT(pe.costs.coverage.mean_p, 12.0) << to_string(a);
    EXPECT_GT(pe.pose.x, 0.03f) << to_string(a);
    EXPECT_LT(pe.pose.x, 0.18f) << to_string(a);
  }
}

TEST(Layout, BoundsAreNeverViolated) {
  const auto g = grid();
  std::mt19937 rng(3);
  cv::Mat1b P(g.rows, g.cols);
  cv::randu(P, 0, 256);
  cv::GaussianBlur(P, P, cv::Size(0, 0), 8);  // smooth hills and valleys: local minima
  const CostMap map(g, P, cv::Mat());
  std::uniform_real_distribution<float> U(-1, 1);
  for (Algorithm a : {Algorithm::praxis, Algorithm::praxis_reparam, Algorithm::bobyqa, Algorithm::cobyla, Algorithm::neldermead,
                      Algorithm::sbplx}) {
    LayoutConfig cfg = roomy();
    cfg.algorithm = a;
    std::vector<Element> es;
    for (int k = 0; k < 4; ++k) {
      Element e = photo("e" + std::to_string(k), {0.3f * U(rng), 0.18f * U(rng)});
      e.s_min = 0.7f + 0.1f * U(rng);
      e.s_max = 0.95f;
      e.preferred_scale = 0.9f;
      e.alpha_min = -0.2f + 0.1f * U(rng);
      e.alpha_max = 0.1f;
      e.facing = 0.6f;  // outside the bounds: the angle cost pulls against the bound
      es.push_back(e);
    }
    const LayoutResult r = place(map, es, cfg);
    for (size_t k = 0; k < es.size(); ++k) {
      for (const ElementPose& v : {r.elements[k].pose, r.elements[k].target}) {
        EXPECT_GE(v.s, es[k].s_min) << to_string(a);
        EXPECT_LE(v.s, es[k].s_max) << to_string(a);
        EXPECT_GE(v.alpha, es[k].alpha_min) << to_string(a);
        EXPECT_LE(v.alpha, es[k].alpha_max) << to_string(a);
      }
    }
    EXPECT_TRUE(all_apart(r, es, cfg.costs)) << to_string(a);
  }
}

TEST(Layout, PinnedElementsStayAndAreObstacles) {
  const auto g = grid();
  cv::Mat1b P(g.rows, g.cols, std::uint8_t{20});
  Layout layout(roomy());
  std::vector<Element> es{photo("pinned", {0, 0}), photo("other", {0.2f, 0})};
  const LayoutResult r0 = layout.update(CostMap(g, P, cv::Mat()), es);
  const ElementPose where = r0.elements[0].pose;
  // Now the pinned one's spot turns bad and the other one's anchor moves onto it.
  es[0].pinned = true;
  es[1].anchor = where.centre();
  P(cells(g, -0.1f, -0.1f, 0.1f, 0.1f)) = 250;
  const LayoutResult r1 = layout.update(CostMap(g, P, cv::Mat()), es);
  EXPECT_EQ(r1.elements[0].status, ElementStatus::pinned);
  EXPECT_EQ(r1.elements[0].pose.x, where.x);  // exactly: a pinned element is not touched
  EXPECT_EQ(r1.elements[0].pose.y, where.y);
  EXPECT_EQ(r1.elements[0].pose.alpha, where.alpha);
  EXPECT_TRUE(r1.elements[1].costs.feasible());  // the other avoids it
  EXPECT_TRUE(all_apart(r1, es, layout.config().costs));
}

TEST(Layout, OverlappingStartsEndApart) {
  const auto g = grid();
  const CostMap map(g, cv::Mat1b(g.rows, g.cols, std::uint8_t{0}), cv::Mat());
  // Five elements with the same anchor: every one's best place is the same spot.
  std::vector<Element> es;
  for (int k = 0; k < 5; ++k) es.push_back(photo("p" + std::to_string(k), {0.05f, 0.02f}));
  const LayoutResult r = place(map, es, roomy());
  for (const auto& pe : r.elements) {
    EXPECT_TRUE(pe.visible());
    EXPECT_TRUE(pe.costs.feasible()) << pe.id;
  }
  EXPECT_TRUE(all_apart(r, es, CostConfig{}));
  // And from overlapping current poses: drag one onto another.
  Layout layout(roomy());
  std::vector<Element> two{photo("a", {-0.1f, 0}), photo("b", {0.1f, 0})};
  const LayoutResult r0 = layout.update(map, two);
  layout.drag("b", r0.elements[0].pose.centre());
  const LayoutResult r1 = layout.update(map, two);
  EXPECT_TRUE(all_apart(r1, two, CostConfig{}));
  EXPECT_EQ(r1.status, LayoutStatus::ok);
}

TEST(Layout, UnusableMapGivesAClearStatusAndTheLeastBadPlacement) {
  const auto g = grid();
  const CostMap map(g, cv::Mat1b(g.rows, g.cols, std::uint8_t{255}), cv::Mat());
  const std::vector<Element> es{photo("a", {0, 0}), photo("b", {0.2f, 0.1f})};
  const LayoutResult r = place(map, es, roomy());
  EXPECT_EQ(r.status, LayoutStatus::no_good_surface);
  EXPECT_FALSE(r.message.empty());
  for (const auto& pe : r.elements) {
    EXPECT_TRUE(pe.visible());
    EXPECT_TRUE(pe.on_bad_surface);
    EXPECT_TRUE(pe.costs.feasible());
    EXPECT_FALSE(pe.reason.empty());
  }
  // Least bad: with P the same everywhere and room for both, each sits on its anchor (c_pos = 0)
  // facing its user; allow 1 mm for the optimiser's tolerance.
  for (size_t k = 0; k < es.size(); ++k) {
    EXPECT_LT((r.elements[k].pose.centre() - es[k].anchor).norm(), 0.001f) << k;
    EXPECT_NEAR(r.elements[k].pose.alpha, es[k].facing, 0.01f) << k;
  }
}

TEST(Layout, ElementsLargerThanTheTableAreRejectedWithAReason) {
  const auto g = grid();  // 0.8 × 0.5 m
  const CostMap map(g, cv::Mat1b(g.rows, g.cols, std::uint8_t{0}), cv::Mat());
  Element big = photo("poster", {0, 0});
  big.width = 1.2f;
  big.height = 0.9f;
  big.s_min = 0.8f;  // 0.96 × 0.72 m at its smallest
  const LayoutResult r = place(map, {big, photo("small", {0, 0})}, roomy());
  EXPECT_EQ(r.elements[0].status, ElementStatus::rejected);
  EXPECT_NE(r.elements[0].reason.find("larger than the table"), std::string::npos) << r.elements[0].reason;
  EXPECT_EQ(r.elements[1].status, ElementStatus::placed);
  EXPECT_EQ(r.status, LayoutStatus::some_hidden);
}

TEST(Layout, BadElementsAreInputErrors) {
  const auto g = grid();
  const CostMap map(g, cv::Mat1b(g.rows, g.cols, std::uint8_t{0}), cv::Mat());
  Element e = photo("x", {0, 0});
  e.s_min = 1.2f;
  EXPECT_THROW(place(map, {e}), InputError);
  e = photo("x", {0, 0});
  e.width = 0;
  EXPECT_THROW(place(map, {e}), InputError);
  EXPECT_THROW(place(map, {photo("x", {0, 0}), photo("x", {0.1f, 0})}), InputError);  // duplicate id
  e = photo("x", {0, 0});
  e.alpha_min = 1;
  e.alpha_max = 0;
  try {
    place(map, {e});
    FAIL();
  } catch (const InputError& err) {
    EXPECT_NE(std::string(err.what()).find("'x'"), std::string::npos);
  }
}

TEST(Layout, DeterministicForTheSameInput) {
  const auto g = grid();
  cv::Mat1b P(g.rows, g.cols);
  cv::randu(P, 0, 256);
  cv::GaussianBlur(P, P, cv::Size(0, 0), 6);
  const CostMap map(g, P, cv::Mat());
  std::vector<Element> es;
  for (int k = 0; k < 6; ++k) es.push_back(photo("e" + std::to_string(k), {-0.25f + 0.1f * k, 0.05f * (k % 2)}, k % 3));
  for (Algorithm a : {Algorithm::praxis, Algorithm::bobyqa, Algorithm::sbplx}) {
    LayoutConfig cfg = roomy();
    cfg.algorithm = a;
    cfg.smoothing = 0.35;
    Layout l1(cfg), l2(cfg);
    for (int step = 0; step < 3; ++step) {
      const LayoutResult r1 = l1.update(map, es), r2 = l2.update(map, es);
      for (size_t k = 0; k < es.size(); ++k) {
        EXPECT_EQ(r1.elements[k].pose.x, r2.elements[k].pose.x);
        EXPECT_EQ(r1.elements[k].pose.y, r2.elements[k].pose.y);
        EXPECT_EQ(r1.elements[k].pose.s, r2.elements[k].pose.s);
        EXPECT_EQ(r1.elements[k].pose.alpha, r2.elements[k].pose.alpha);
      }
      EXPECT_FALSE(r1.budget_exhausted);
    }
  }
}

TEST(Layout, ShrinksThenHidesTheLowestPriority) {
  // A strip 0.295 × 0.12 m, all good. Four 0.14 × 0.10 m elements (s ∈ [0.5, 1]) anchored at
  // its centre. The first takes the middle at full size; each side then has room for one
  // element at s ≤ 0.525 only; the fourth finds no place at any scale and is hidden.
  const auto g = surface::TableGrid::covering(-0.1475f, -0.06f, 0.1475f, 0.06f);
  const CostMap map(g, cv::Mat1b(g.rows, g.cols, std::uint8_t{0}), cv::Mat());
  std::vector<Element> es;
  for (int k = 0; k < 4; ++k) {
    Element e;
    e.id = "p" + std::to_string(k);
    e.width = 0.14f;
    e.height = 0.10f;
    e.s_min = 0.5f;
    e.alpha_min = e.alpha_max = 0;
    e.priority = 10 - k;
    es.push_back(e);
  }
  std::swap(es[0], es[3]);  // input order is not priority order
  const LayoutResult r = place(map, es, roomy());
  const PlacedElement* top = r.find("p0");
  ASSERT_TRUE(top);
  EXPECT_EQ(top->status, ElementStatus::placed);
  EXPECT_NEAR(top->pose.s, 1.0f, 1e-3f);
  for (const char* id : {"p1", "p2"}) {
    const PlacedElement* pe = r.find(id);
    EXPECT_TRUE(pe->status == ElementStatus::placed || pe->status == ElementStatus::shrunk) << id << " " << to_string(pe->status);
    EXPECT_LE(pe->pose.s, 0.53f) << id;
    EXPECT_TRUE(pe->costs.feasible()) << id;
  }
  const PlacedElement* last = r.find("p3");
  EXPECT_EQ(last->status, ElementStatus::hidden);
  EXPECT_FALSE(last->reason.empty());
  EXPECT_EQ(r.status, LayoutStatus::some_hidden);
  EXPECT_TRUE(all_apart(r, es, CostConfig{}));
}

TEST(Layout, HysteresisKeepsItStillSmoothingMovesItGradually) {
  const auto g = grid();
  cv::Mat1b P(g.rows, g.cols, std::uint8_t{0});
  LayoutConfig cfg = roomy();
  cfg.smoothing = 0.5;
  Layout layout(cfg);
  const std::vector<Element> es{photo("a", {0, 0})};
  const LayoutResult r0 = layout.update(CostMap(g, P, cv::Mat()), es);
  // Slight noise on the map: the place is hardly worse, it stays exactly.
  cv::Mat1b noisy = P.clone();
  cv::randu(noisy, 0, 6);
  const LayoutResult r1 = layout.update(CostMap(g, noisy, cv::Mat()), es);
  EXPECT_EQ(r1.elements[0].pose.x, r0.elements[0].pose.x);
  EXPECT_EQ(r1.elements[0].pose.y, r0.elements[0].pose.y);
  EXPECT_FALSE(r1.elements[0].moved);
  // A document slides under it: it moves, over several updates, never jumping all the way.
  P(cells(g, -0.1f, -0.08f, 0.1f, 0.08f)) = 240;
  const CostMap bad(g, P, cv::Mat());
  const LayoutResult r2 = layout.update(bad, es);
  EXPECT_TRUE(r2.elements[0].moved);
  const float total = (r2.elements[0].target.centre() - r0.elements[0].pose.centre()).norm();
  const float first = (r2.elements[0].pose.centre() - r0.elements[0].pose.centre()).norm();
  EXPECT_GT(total, 0.05f);
  EXPECT_NEAR(first, 0.5f * total, 0.01f * total);  // half the way (smoothing 0.5)
  LayoutResult r = r2;
  for (int k = 0; k < 20; ++k) r = layout.update(bad, es);
  EXPECT_LT((r.elements[0].pose.centre() - r.elements[0].target.centre()).norm(), cfg.snap_distance);
}

TEST(Layout, FindsAFreeSpotAtTheEdgeOfTheSearchDisc) {
  // The free-spot scan looks at the inner part of its disc first and at the rest only when the
  // bound c_pos puts on the rest says it could hold better spots. Unusable surface (P = 255)
  // everywhere but a 11.5 × 12 cm patch 23.5–35 cm east of the anchor. The element's scan step is
  // 1.875 cm (a quarter of its 7.5 cm height), so the disc (25 cm) reaches 24.4 cm and its inner
  // part (5/6) 18.75 cm: only candidates of the outer ring touch the patch (a box centred at
  // 18.75 cm ends at 23.75 cm). Every inner start scores >= 1 (P alone); the best outer one
  // ≈ 0.9. The element must end on the patch, which no refinement from the inner starts reaches
  // (flat P: nothing to follow) — so this fails if the outer ring were never scanned.
  const auto g = grid();
  cv::Mat1b P(g.rows, g.cols, std::uint8_t{255});
  P(cells(g, 0.235f, -0.06f, 0.35f, 0.06f)) = 0;
  const CostMap map(g, P, cv::Mat());
  const std::vector<Element> es{photo("a", {0.0f, 0.0f})};
  const LayoutResult r = place(map, es, roomy());
  ASSERT_EQ(r.elements[0].status, ElementStatus::placed);
  EXPECT_LT(r.elements[0].costs.coverage.mean_p, 10.0) << "x = " << r.elements[0].pose.x;
  EXPECT_GT(r.elements[0].pose.x, 0.23f);
}

TEST(Layout, TotalCostMatchesTheCostsTermByTerm) {
  // total_cost (the layout's own scoring, with its cheap exclusions of far rectangles, lines and
  // anchors) against the terms computed directly: element_costs + crossing_weight × (leader lines
  // crossed + other anchors within anchor_radius of the line), and feasible = no overlap. Random
  // sets of five elements packed into 20 cm, anchors placed at 0.5–1.5 anchor_radius from other
  // lines on purpose, so the exclusions' boundaries are exercised. Exact equality is expected up
  // to summation order (1e-9).
  const auto g = grid();
  cv::Mat1b P(g.rows, g.cols);
  cv::randu(P, 0, 256);
  const CostMap map(g, P, cv::Mat());
  const CostConfig cc;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> U(-0.1f, 0.1f), A(-0.6f, 0.6f), S(0.6f, 1.0f), F(0.5f, 1.5f), T(0.0f, 1.0f);
  int crossings_seen = 0, near_anchors_seen = 0, overlaps_seen = 0;
  for (int trial = 0; trial < 400; ++trial) {
    std::vector<Element> es;
    std::vector<ElementPose> poses;
    for (int k = 0; k < 5; ++k) {
      Element e = photo("e" + std::to_string(k), {U(rng), U(rng)});
      e.width = 0.03f + 0.05f * T(rng);
      e.height = 0.02f + 0.04f * T(rng);
      ElementPose v{U(rng), U(rng), S(rng), A(rng)};
      if (k >= 2 && trial % 2 == 0) {
        // This anchor near the leader line of element k - 2, at 0.5–1.5 anchor_radius from it.
        const Eigen::Vector2f a0 = es[static_cast<size_t>(k - 2)].anchor, c0 = poses[static_cast<size_t>(k - 2)].centre();
        const Eigen::Vector2f d = c0 - a0;
        if (d.norm() > 1e-3f) {
          const Eigen::Vector2f nrm = Eigen::Vector2f(-d.y(), d.x()).normalized();
          e.anchor = a0 + T(rng) * d + F(rng) * cc.anchor_radius * nrm;
        }
      }
      es.push_back(e);
      poses.push_back(v);
    }
    double expected = 0;
    bool expected_feasible = true;
    for (size_t i = 0; i < es.size(); ++i) {
      const ElementCosts c = element_costs(map, es[i], poses[i], cc);
      int crossings = 0;
      for (size_t j = 0; j < i; ++j) {
        if (overlap_area(element_rect(es[i], poses[i], 0.5f * cc.min_gap), element_rect(es[j], poses[j], 0.5f * cc.min_gap)) > 0) {
          expected_feasible = false;
          ++overlaps_seen;
        }
        if ((es[j].anchor - es[i].anchor).norm() > cc.anchor_radius && segments_cross(es[i].anchor, poses[i].centre(), es[j].anchor, poses[j].centre())) {
          ++crossings;
          ++crossings_seen;
        }
      }
      for (size_t j = 0; j < es.size(); ++j)
        if ((es[j].anchor - es[i].anchor).norm() > cc.anchor_radius && point_segment_distance(es[j].anchor, es[i].anchor, poses[i].centre()) < cc.anchor_radius) {
          ++crossings;
          ++near_anchors_seen;
        }
      if (!c.feasible()) expected_feasible = false;
      expected += c.weighted + cc.crossing_weight * crossings;
    }
    bool feasible = true;
    const double got = total_cost(map, es, poses, cc, &feasible);
    ASSERT_NEAR(got, expected, 1e-9) << "trial " << trial;
    ASSERT_EQ(feasible, expected_feasible) << "trial " << trial;
  }
  // The random sets did exercise every term.
  EXPECT_GT(crossings_seen, 50);
  EXPECT_GT(near_anchors_seen, 50);
  EXPECT_GT(overlaps_seen, 50);
}

}  // namespace
}  // namespace flowput::layout
