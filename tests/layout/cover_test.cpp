// Lasting cover (Layout::update with a BodyCover): a hand passing over an element for less than
// cover_hold_s leaves it exactly where it was; a hand resting on it for longer moves it out from
// under the hand, not before cover_hold_s, stays away while the hand rests and returns when it
// lifts; a hand reaching for it where it went does not chase it on; random places, sizes, hands
// and hold times.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>

#include "core/error.hpp"
#include "layout/layout.hpp"

namespace flowput::layout {
namespace {

struct Scene {
  surface::TableGrid g = surface::TableGrid::covering(-0.4f, -0.3f, 0.4f, 0.3f);
  cv::Mat1b P = cv::Mat1b(g.rows, g.cols, std::uint8_t{20});
};

// A hand-and-forearm blob: a disc of radius r at `at` and a 7 cm band from it to the south edge.
cv::Mat1b body_mask(const surface::TableGrid& g, const Eigen::Vector2f& at, float r) {
  cv::Mat1b m(g.rows, g.cols, std::uint8_t{0});
  const Eigen::Vector2f c = g.to_cell(at), edge = g.to_cell({at.x(), g.y_min});
  cv::circle(m, {static_cast<int>(c.x()), static_cast<int>(c.y())}, static_cast<int>(r / g.cell), 255, cv::FILLED);
  cv::line(m, {static_cast<int>(c.x()), static_cast<int>(c.y())}, {static_cast<int>(edge.x()), static_cast<int>(edge.y())}, 255,
           static_cast<int>(0.07f / g.cell));
  return m;
}

double share_under(const surface::TableGrid& g, const cv::Mat1b& mask, const Element& e, const ElementPose& v) {
  const auto c = element_rect(e, v).corners();
  int on = 0, n = 0;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j, ++n) {
      const Eigen::Vector2f q = g.to_cell(c[0] + (i + 0.5f) / 20 * (c[1] - c[0]) + (j + 0.5f) / 20 * (c[3] - c[0]));
      on += mask(static_cast<int>(q.y()), static_cast<int>(q.x())) != 0;
    }
  return static_cast<double>(on) / n;
}

TEST(Cover, AShortPassDoesNotMoveALastingCoverDoes) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> x(-0.2f, 0.2f), y(-0.1f, 0.15f), w(0.06f, 0.12f), r(0.04f, 0.07f), hold(0.5f, 1.5f);
  for (int trial = 0; trial < 8; ++trial) {
    Scene s;
    const CostMap map(s.g, s.P, cv::Mat());
    Element e;
    e.id = "photo";
    e.width = w(rng), e.height = 0.7f * e.width;
    e.anchor = {x(rng), y(rng)};
    Element other = e;  // a second element elsewhere, never covered
    other.id = "label";
    other.anchor = {e.anchor.x() > 0 ? -0.3f : 0.3f, 0.2f};
    LayoutConfig cfg;
    cfg.time_budget_ms = 1000;
    cfg.cover_hold_s = hold(rng);
    Layout layout(cfg);
    const double dt = 0.1;  // a layout update every 100 ms
    LayoutResult res = layout.update(map, {e, other}, {cv::Mat1b(), 0.0});
    for (int k = 1; k < 10; ++k) res = layout.update(map, {e, other}, {cv::Mat1b(), k * dt});  // settled
    const ElementPose start = res.elements[0].pose;
    const ElementPose other_start = res.elements[1].pose;
    // A hand over it for less than the hold time (the last frame with it 1.5 updates before the hold is reached), then gone.
    const cv::Mat1b hand = body_mask(s.g, start.centre() + Eigen::Vector2f(0.01f * x(rng), 0.01f * y(rng)), r(rng));
    ASSERT_GT(share_under(s.g, hand, e, start), cfg.cover_share) << trial;
    double t = 1.0;
    const int pass_frames = static_cast<int>(std::floor(cfg.cover_hold_s / dt - 1.5));
    for (int k = 0; k < pass_frames; ++k, t += dt) {
      res = layout.update(map, {e, other}, {hand, t});
      EXPECT_EQ(res.elements[0].pose.centre(), start.centre()) << trial << " frame " << k;
    }
    for (int k = 0; k < 5; ++k, t += dt) res = layout.update(map, {e, other}, {cv::Mat1b(), t});
    EXPECT_EQ(res.elements[0].pose.centre(), start.centre()) << trial;
    // The hand rests on it: it stays until the hold time has passed, then leaves from under it.
    const double t_rest = t;
    bool moved_early = false;
    for (int k = 0; k < static_cast<int>((cfg.cover_hold_s + 1.5) / dt); ++k, t += dt) {
      res = layout.update(map, {e, other}, {hand, t});
      if (t - t_rest < cfg.cover_hold_s - 1e-6 && res.elements[0].pose.centre() != start.centre()) moved_early = true;
    }
    EXPECT_FALSE(moved_early) << trial;
    const PlacedElement& pe = res.elements[0];
    EXPECT_TRUE(pe.visible()) << trial;
    EXPECT_LT(share_under(s.g, hand, e, pe.target), cfg.cover_share) << trial;  // out from under the hand (target; the shown pose glides there)
    EXPECT_LT(share_under(s.g, hand, e, pe.pose), 0.5 * share_under(s.g, hand, e, start)) << trial;
    EXPECT_EQ(res.elements[1].pose.centre(), other_start.centre()) << trial;  // the uncovered one never moved
    // The hand lifts: its place near the anchor is free again and clearly better, so it returns.
    for (int k = 0; k < 40; ++k, t += dt) res = layout.update(map, {e, other}, {cv::Mat1b(), t});
    EXPECT_LT((res.elements[0].pose.centre() - start.centre()).norm(), 0.002f) << trial;
  }
}

// The element that left goes on keeping off the cover it left from while that hand rests, but a
// second hand reaching for it where it went (for less than the hold time, as a hand does before
// it touches) does not chase it on: its target stays. Keeping off each frame's cover instead
// would move it at once, every frame the reaching hand covers it.
TEST(Cover, AHandReachingForAnElementThatLeftDoesNotChaseItOn) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> x(-0.15f, 0.15f), y(-0.05f, 0.1f), w(0.06f, 0.1f);
  for (int trial = 0; trial < 8; ++trial) {
    Scene s;
    const CostMap map(s.g, s.P, cv::Mat());
    Element e;
    e.id = "palette";
    e.width = w(rng), e.height = 0.6f * e.width;
    e.anchor = {x(rng), y(rng)};
    LayoutConfig cfg;
    cfg.time_budget_ms = 1000;
    cfg.cover_hold_s = 0.5;
    Layout layout(cfg);
    const double dt = 0.1;
    double t = 0;
    LayoutResult res;
    for (int k = 0; k < 10; ++k, t += dt) res = layout.update(map, {e}, {cv::Mat1b(), t});
    const ElementPose start = res.elements[0].pose;
    const cv::Mat1b resting = body_mask(s.g, start.centre(), 0.05f);
    for (int k = 0; k < 8; ++k, t += dt) res = layout.update(map, {e}, {resting, t});  // leaves after 0.5 s
    ASSERT_LT(share_under(s.g, resting, e, res.elements[0].target), cfg.cover_share) << trial;
    for (int k = 0; k < 30; ++k, t += dt) res = layout.update(map, {e}, {resting, t});  // arrived where it went
    const ElementPose went = res.elements[0].target;
    ASSERT_LT((res.elements[0].pose.centre() - went.centre()).norm(), 0.002f) << trial;
    // The resting hand stays; a second one reaches over where the element went, for 0.4 s.
    cv::Mat1b both = resting | body_mask(s.g, went.centre(), 0.03f);
    ASSERT_GT(share_under(s.g, both, e, went), cfg.cover_share) << trial;
    for (int k = 0; k < 4; ++k, t += dt) {
      res = layout.update(map, {e}, {both, t});
      EXPECT_LT((res.elements[0].target.centre() - went.centre()).norm(), 0.002f) << trial << " frame " << k;
    }
  }
}

TEST(Cover, PinnedStaysAndABadMaskIsAnInputError) {
  Scene s;
  const CostMap map(s.g, s.P, cv::Mat());
  Element e;
  e.id = "pinned";
  e.anchor = {0.05f, 0.0f};
  LayoutConfig cfg;
  cfg.time_budget_ms = 1000;
  Layout layout(cfg);
  const ElementPose start = layout.update(map, {e}).elements[0].pose;
  e.pinned = true;
  const cv::Mat1b hand = body_mask(s.g, start.centre(), 0.06f);
  LayoutResult r;
  for (int k = 0; k < 30; ++k) r = layout.update(map, {e}, {hand, 0.1 * k});
  EXPECT_EQ(r.elements[0].pose.centre(), start.centre());
  EXPECT_THROW(layout.update(map, {e}, {cv::Mat1b(10, 10, std::uint8_t{0}), 4.0}), InputError);
}

}  // namespace
}  // namespace flowput::layout
