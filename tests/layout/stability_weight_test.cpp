// Element::w_stability: the per-element factor on LayoutConfig::hysteresis (§8.4). A moderately
// worse patch slides under a placed element: with the default weight the gain of moving exceeds
// the hysteresis and it moves; with a high weight the same gain is below its (scaled) hysteresis
// and it stays exactly where it was.
#include <gtest/gtest.h>

#include "core/error.hpp"
#include "layout/layout.hpp"

namespace flowput::layout {
namespace {

surface::TableGrid grid() { return surface::TableGrid::covering(-0.4f, -0.25f, 0.4f, 0.25f); }

cv::Rect cells(const surface::TableGrid& g, float x0, float y0, float x1, float y1) {
  const Eigen::Vector2f a = g.to_cell({x0, y1}), b = g.to_cell({x1, y0});
  return cv::Rect(cv::Point(static_cast<int>(a.x()), static_cast<int>(a.y())), cv::Point(static_cast<int>(b.x()), static_cast<int>(b.y())));
}

struct Outcome {
  ElementPose before, after;
  bool moved = false;
};

Outcome run(float w_stability) {
  const auto g = grid();
  cv::Mat1b P(g.rows, g.cols, std::uint8_t{0});
  LayoutConfig cfg;
  cfg.time_budget_ms = 10000;  // no dependence on the machine's speed
  cfg.smoothing = 1.0;
  Layout layout(cfg);
  Element e;
  e.id = "photo";
  e.anchor = {0, 0};
  e.w_stability = w_stability;
  const std::vector<Element> es{e};
  Outcome out;
  out.before = layout.update(CostMap(g, P, cv::Mat()), es).elements[0].pose;
  // A patch of P 120 (of 255) under it and around: moving off it is clearly better, but not hugely.
  P(cells(g, -0.1f, -0.08f, 0.1f, 0.08f)) = 120;
  const CostMap worse(g, P, cv::Mat());
  const LayoutResult r = layout.update(worse, es);
  out.after = r.elements[0].target;
  out.moved = r.elements[0].moved;
  return out;
}

TEST(StabilityWeight, AHigherWeightKeepsAnElementWhereTheDefaultMoves) {
  const LayoutConfig defaults;
  const Outcome normal = run(1.0f);
  ASSERT_TRUE(normal.moved);
  EXPECT_GT((normal.after.centre() - normal.before.centre()).norm(), 0.02f);
  // The premise, measured rather than assumed: the best new place is better than the old one by
  // more than the default hysteresis but by less than 20× it (the weighted costs are each ≤ 1,
  // the P part of the old place is 120/255 ≈ 0.47, so the gain is below 0.47 < 20 × 0.03).
  Element e;
  e.anchor = {0, 0};
  const auto g = grid();
  cv::Mat1b P(g.rows, g.cols, std::uint8_t{0});
  P(cells(g, -0.1f, -0.08f, 0.1f, 0.08f)) = 120;
  const CostMap worse(g, P, cv::Mat());
  const double gain = element_costs(worse, e, normal.before, defaults.costs).weighted - element_costs(worse, e, normal.after, defaults.costs).weighted;
  EXPECT_GT(gain, defaults.hysteresis);
  EXPECT_LT(gain, 20 * defaults.hysteresis);

  const Outcome steady = run(20.0f);
  EXPECT_FALSE(steady.moved);
  // Bit-identical: the hysteresis kept its place, it was not re-optimised nearby.
  EXPECT_EQ(steady.after.x, steady.before.x);
  EXPECT_EQ(steady.after.y, steady.before.y);
  EXPECT_EQ(steady.before.x, normal.before.x);  // both started from the same place
}

TEST(StabilityWeight, ZeroMovesForAnyGainAndNegativeIsAnInputError) {
  EXPECT_TRUE(run(0.0f).moved);
  const auto g = grid();
  const cv::Mat1b P(g.rows, g.cols, std::uint8_t{0});
  Layout layout;
  Element e;
  e.id = "bad";
  e.w_stability = -1;
  EXPECT_THROW(layout.update(CostMap(g, P, cv::Mat()), {e}), InputError);
}

}  // namespace
}  // namespace flowput::layout
