// Costs against hand-computed values and brute force on synthetic maps.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "core/angles.hpp"
#include "core/error.hpp"
#include "layout/costs.hpp"

namespace flowput::layout {
namespace {


surface::TableGrid small_grid() { return surface::TableGrid::covering(-0.2f, -0.1f, 0.2f, 0.1f); }  // 200 x 100 cells

Element elem(float w, float h) {
  Element e;
  e.id = "e";
  e.width = w;
  e.height = h;
  return e;
}

TEST(Costs, UniformMapGivesItsValueAtAnyAngle) {
  const auto g = small_grid();
  const CostMap map(g, cv::Mat1b(g.rows, g.cols, std::uint8_t{100}), cv::Mat());
  for (float a : {0.0f, 0.3f, kPi / 4, 1.2f}) {
    const Coverage c = map.cover(element_rect(elem(0.08f, 0.05f), {0.01f, 0.0f, 1.0f, a}));
    EXPECT_NEAR(c.mean_p, 100.0, 1e-9) << a;  // exact: every row's integral of a constant
    EXPECT_EQ(c.outside_fraction, 0.0);
    // Area measured row by row: within one row's width times the height extent of the slanted ends.
    EXPECT_NEAR(c.area_cells * 4e-6, 0.08 * 0.05, 0.08 * 0.05 * 0.03) << a;
  }
}

TEST(Costs, HalfMapsAndOffMapShare) {
  const auto g = small_grid();
  cv::Mat1b P(g.rows, g.cols, std::uint8_t{0});
  P(cv::Rect(100, 0, 100, g.rows)) = 200;  // east half (x >= 0) is 200
  const CostMap map(g, P, cv::Mat());
  // Straddling x = 0 symmetrically: half the area at 0, half at 200 → 100. Also rotated by 45°
  // (still symmetric about the line x = 0).
  EXPECT_NEAR(map.cover(element_rect(elem(0.06f, 0.04f), {0, 0, 1, 0})).mean_p, 100.0, 1e-3);
  EXPECT_NEAR(map.cover(element_rect(elem(0.06f, 0.06f), {0, 0, 1, kPi / 4})).mean_p, 100.0, 1.0);
  // (Tolerances 1e-3: positions are float metres, so edges sit within ~1e-7 m ≈ 5e-5 cell of
  // where they are meant to be.)
  // A quarter east of 0: (3·0 + 1·200) / 4 = 50.
  EXPECT_NEAR(map.cover(element_rect(elem(0.08f, 0.04f), {-0.02f, 0, 1, 0})).mean_p, 50.0, 1e-3);
  // Centre on the west edge: half off the map (255), half on P = 0 → 127.5.
  const Coverage c = map.cover(element_rect(elem(0.06f, 0.04f), {-0.2f, 0, 1, 0}));
  EXPECT_NEAR(c.outside_fraction, 0.5, 1e-5);
  EXPECT_NEAR(c.mean_p, 127.5, 1e-3);
}

TEST(Costs, MeanPMatchesSupersampledBruteForce) {
  const auto g = small_grid();
  std::mt19937 rng(7);
  cv::Mat1b P(g.rows, g.cols);
  cv::randu(P, 0, 256);
  const CostMap map(g, P, cv::Mat());
  std::uniform_real_distribution<float> U(-1, 1);
  for (int t = 0; t < 20; ++t) {
    const ElementPose v{0.1f * U(rng), 0.04f * U(rng), 1.0f, kPi * U(rng)};
    const RotatedRect r = element_rect(elem(0.07f, 0.04f), v);
    // Brute force: 8 × 8 samples per cell, point-in-rectangle.
    const Eigen::Vector2f u(std::cos(v.alpha), std::sin(v.alpha)), w(-u.y(), u.x());
    double sum = 0;
    long n = 0;
    for (int row = 0; row < g.rows; ++row)
      for (int col = 0; col < g.cols; ++col)
        for (int sy = 0; sy < 8; ++sy)
          for (int sx = 0; sx < 8; ++sx) {
            const Eigen::Vector2f p(g.x_min + (col + (sx + 0.5f) / 8) * g.cell, g.y_max() - (row + (sy + 0.5f) / 8) * g.cell);
            const Eigen::Vector2f d = p - r.centre;
            if (std::abs(d.dot(u)) <= r.half_w && std::abs(d.dot(w)) <= r.half_h) {
              sum += P(row, col);
              ++n;
            }
          }
    // Tolerance: the integral image samples each row at its centre line, so a slanted edge is
    // resolved to about half a cell; on uniform random P (σ ≈ 74) over ~700 cells this leaves a
    // difference of a few P units. 4 units = 1.6 % of the range.
    EXPECT_NEAR(map.cover(r).mean_p, sum / n, 4.0) << t;
  }
}

TEST(Costs, ObstacleCellsUnderTheRectangle) {
  const auto g = small_grid();
  cv::Mat1b obs(g.rows, g.cols, std::uint8_t{0});
  obs(50, 150) = 255;  // centre at x = 0.101, y = −0.001
  const CostMap map(g, cv::Mat1b(g.rows, g.cols, std::uint8_t{0}), obs);
  EXPECT_EQ(map.cover(element_rect(elem(0.04f, 0.04f), {-0.05f, 0, 1, 0})).obstacle_cells, 0.0);
  EXPECT_NEAR(map.cover(element_rect(elem(0.04f, 0.04f), {0.101f, -0.001f, 1, 0.3f})).obstacle_cells, 1.0, 1e-6);
  const auto b = map.box(140, 40, 160, 60);
  EXPECT_EQ(b.obstacle_cells, 1.0);
  EXPECT_EQ(b.cells, 400.0);
}

TEST(Costs, NormalisedTermsHandComputed) {
  const auto g = small_grid();
  const CostMap map(g, cv::Mat1b(g.rows, g.cols, std::uint8_t{51}), cv::Mat());
  Element e = elem(0.02f, 0.02f);
  e.anchor = {-0.03f, -0.04f};
  e.s_min = 0.6f;
  e.s_max = 1.0f;
  CostConfig cfg;  // distance_norm 0.5 m
  const ElementCosts c = element_costs(map, e, {0.0f, 0.0f, 0.8f, kPi / 4}, cfg);
  EXPECT_NEAR(c.c_P, 0.2, 1e-6);          // 51 / 255
  EXPECT_NEAR(c.c_pos, 0.05 / 0.5, 1e-6);  // 3-4-5 triangle: 5 cm
  EXPECT_NEAR(c.c_angle, 0.25, 1e-6);      // π/4 of π
  EXPECT_NEAR(c.c_scale, 0.5, 1e-6);       // 0.2 of the 0.4 range
  EXPECT_NEAR(c.weighted, 0.2 + 0.1 + 0.25 + 0.5, 1e-6);
  // Wrapping: −3π/4 against 3π/4 is π/2 apart, not 3π/2.
  EXPECT_NEAR(normalised_angle_cost(-3 * kPi / 4, 3 * kPi / 4), 0.5, 1e-6);
  // Far away: clamped at 1.
  EXPECT_NEAR(element_costs(map, e, {0.5f, 0.5f, 1, 0}, cfg).c_pos, 1.0, 1e-9);
}

TEST(Costs, OverlapAreaIdentities) {
  const RotatedRect a{{0, 0}, 0.05f, 0.05f, 0};
  EXPECT_NEAR(overlap_area(a, {{0.05f, 0}, 0.05f, 0.05f, 0}), 0.05 * 0.1, 1e-8);
  EXPECT_NEAR(overlap_area(a, a), 0.01, 1e-8);
  EXPECT_EQ(overlap_area(a, {{0.2f, 0}, 0.05f, 0.05f, 0}), 0.0);
  // A square and the same square turned by 45°: a regular octagon of area 2(√2 − 1)·side².
  EXPECT_NEAR(overlap_area(a, {{0, 0}, 0.05f, 0.05f, kPi / 4}), 2 * (std::sqrt(2.0) - 1) * 0.01, 1e-7);
  // Symmetric.
  const RotatedRect b{{0.03f, 0.02f}, 0.04f, 0.02f, 0.7f};
  EXPECT_NEAR(overlap_area(a, b), overlap_area(b, a), 1e-9);
}

TEST(Costs, SegmentsAndDistances) {
  EXPECT_TRUE(segments_cross({0, 0}, {1, 1}, {0, 1}, {1, 0}));
  EXPECT_FALSE(segments_cross({0, 0}, {1, 1}, {2, 0}, {3, 1}));
  EXPECT_FALSE(segments_cross({0, 0}, {1, 0}, {1, 0}, {2, 1}));  // touching ends do not cross
  EXPECT_NEAR(point_segment_distance({0.5f, 1}, {0, 0}, {1, 0}), 1.0, 1e-7);
  EXPECT_NEAR(point_segment_distance({2, 0}, {0, 0}, {1, 0}), 1.0, 1e-7);
}

TEST(Costs, BadMapsAreInputErrors) {
  const auto g = small_grid();
  EXPECT_THROW(CostMap(g, cv::Mat1b(10, 10), cv::Mat()), InputError);
  EXPECT_THROW(CostMap(g, cv::Mat1f(g.rows, g.cols), cv::Mat()), InputError);
  EXPECT_THROW(CostMap(g, cv::Mat1b(g.rows, g.cols), cv::Mat1b(3, 3)), InputError);
}

}  // namespace
}  // namespace flowput::layout

namespace flowput::layout {
namespace {

// A table-like P: smooth variation (blurred noise) plus sharp-edged patches (documents, shadows),
// and a few obstacle blobs.
void table_like(const surface::TableGrid& g, std::mt19937& rng, cv::Mat1b& P, cv::Mat1b& obs) {
  cv::Mat1f n(g.rows, g.cols);
  cv::randu(n, 0.0f, 255.0f);
  cv::GaussianBlur(n, n, cv::Size(0, 0), 6.0);
  cv::normalize(n, n, 0, 200, cv::NORM_MINMAX);
  n.convertTo(P, CV_8U);
  std::uniform_int_distribution<int> C(0, g.cols - 1), R(0, g.rows - 1), S(5, 40), V(0, 255);
  // Each draw in its own statement: the order function arguments are evaluated in is unspecified
  // (gcc and clang differ), and the map must not depend on the compiler.
  for (int k = 0; k < 6; ++k) {
    const int v = V(rng), h = S(rng), w = S(rng), r = R(rng), c = C(rng);
    cv::rectangle(P, cv::Rect(c, r, w, h), cv::Scalar(v), cv::FILLED);
  }
  obs = cv::Mat1b(g.rows, g.cols, std::uint8_t{0});
  for (int k = 0; k < 3; ++k) {
    const int radius = S(rng) / 3, r = R(rng), c = C(rng);
    cv::circle(obs, cv::Point(c, r), radius, cv::Scalar(255), cv::FILLED);
  }
}

TEST(Costs, BandedCoverMatchesRowByRow) {
  // The banded c_P (CoverConfig) against the row-by-row one on table-like random maps and
  // random rectangles 2–16 cm: feasibility (obstacles, off-map) must be identical — the banded
  // sum is only used where the bounding box is clear — and the mean P close. Tolerance: a band
  // of 4 rows enters and leaves at its middle line, so up to ~2 rows at each end of a 3 cm tall
  // rectangle (15 rows) could be counted differently; on a map whose P jumps by up to 255 at patch
  // edges that can move the mean by ~6 units at worst; the mean deviation over many poses must
  // stay far smaller (< 1 unit), or the optimiser would see a different landscape.
  // Measured: max 2.3, mean 0.07 (bands use exactly the row-by-row rows; only the interval
  // on a band's middle line instead of each row's differs, at slanted edges over P jumps).
  const auto g = surface::TableGrid::covering(-0.3f, -0.2f, 0.3f, 0.2f);  // 300 x 200 cells
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> U(-1, 1), L(0.02f, 0.16f);
  double max_dev = 0, sum_dev = 0;
  int n = 0, banded = 0;
  for (int m = 0; m < 5; ++m) {
    cv::Mat1b P, obs;
    table_like(g, rng, P, obs);
    const CostMap map(g, P, obs);
    const CostMap plain(g, P, obs, CoverConfig{1, 0.0f});
    for (int t = 0; t < 400; ++t) {
      const ElementPose v{0.3f * U(rng), 0.2f * U(rng), 1.0f, kPi * U(rng)};
      const float h = L(rng), w = L(rng);  // one by one: the sample must not depend on the compiler
      const RotatedRect r = element_rect(elem(w, h), v);
      const Coverage a = map.cover(r), b = map.cover_exact(r), c = plain.cover(r);
      EXPECT_EQ(a.obstacle_cells, b.obstacle_cells) << m << " " << t;
      EXPECT_EQ(a.outside_fraction, b.outside_fraction) << m << " " << t;
      EXPECT_EQ(b.mean_p, c.mean_p);  // band_rows = 1 is the row-by-row sum
      const double dev = std::abs(a.mean_p - b.mean_p);
      if (a.area_cells != b.area_cells) ++banded;
      max_dev = std::max(max_dev, dev);
      sum_dev += dev;
      ++n;
    }
  }
  std::printf("banded %d of %d, max |dP| %.3f, mean |dP| %.4f\n", banded, n, max_dev, sum_dev / n);
  EXPECT_GT(banded, n / 4);  // the fast path is actually taken
  EXPECT_LT(max_dev, 4.0);
  EXPECT_LT(sum_dev / n, 0.3);
}

TEST(Costs, BandRowsMustBePositive) {
  const auto g = small_grid();
  EXPECT_THROW(CostMap(g, cv::Mat1b(g.rows, g.cols, std::uint8_t{0}), cv::Mat(), CoverConfig{0, 0.03f}), InputError);
}

}  // namespace
}  // namespace flowput::layout
