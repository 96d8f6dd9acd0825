// The four parts of the projectability map against values computed by hand on synthetic maps.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/error.hpp"
#include "surface/projectability.hpp"

namespace flowput::surface {
namespace {

// A seen, flat, uniform map of `grey` (every channel), height 0, IR 1000.
TableMap uniform_map(int cols, int rows, std::uint8_t grey) {
  TableMap m;
  m.grid = TableGrid::covering(0, 0, cols * 0.002f, rows * 0.002f);
  m.grid.cols = cols, m.grid.rows = rows;
  m.color = cv::Mat3b(rows, cols, cv::Vec3b(grey, grey, grey));
  m.ir = cv::Mat1f(rows, cols, 1000.0f);
  m.height = cv::Mat1f::zeros(rows, cols);
  m.seen = cv::Mat1b(rows, cols, 255);
  return m;
}

ProjectabilityConfig plain() {
  ProjectabilityConfig c;
  c.color_spread = 0;  // no max filter: the raw Sobel response
  c.depth_blur = 0;
  c.white_level = 250;
  return c;
}

TEST(Projectability, ColourStepGivesTheSobelMagnitudeComputedByHand) {
  // Left half grey 200, right half grey 100 on one channel only (red); columns 0..19 | 20..39.
  TableMap m = uniform_map(40, 30, 200);
  for (int r = 0; r < 30; ++r)
    for (int c = 20; c < 40; ++c) m.color(r, c)[0] = 100;
  const ProjectabilityConfig cfg = plain();
  const ProjectabilityMap p = compute_projectability(m, {}, cfg);
  // By hand: the Sobel x kernel [-1 0 1; -2 0 2; -1 0 1] at column 19 or 20 sees a step of
  // -100 across it in all three rows: gx = -(1 + 2 + 1) * 100 = -400, gy = 0; |g| / 4 = 100 grey
  // levels, times color_gain 2 = 200. Columns 18 and 21 see no step: 0. Exact up to rounding.
  EXPECT_EQ(p.smooth(15, 19), 200);
  EXPECT_EQ(p.smooth(15, 20), 200);
  EXPECT_EQ(p.smooth(15, 18), 0);
  EXPECT_EQ(p.smooth(15, 21), 0);
  // A 45° colour ramp: grey rises by 10 per column and per row (green channel only): across the
  // kernel's span (c−1 to c+1) the difference is 20, so gx = gy = 4 · 20 = 80; |g| / 4 = 20·√2 =
  // 28.28 → C = 2 · 28.28 = 56.6 → 57.
  TableMap d = uniform_map(20, 20, 0);
  for (int r = 0; r < 20; ++r)
    for (int c = 0; c < 20; ++c) d.color(r, c)[1] = static_cast<std::uint8_t>(10 * c + 10 * r);
  EXPECT_EQ(compute_projectability(d, {}, cfg).smooth(5, 5), 57);
}

TEST(Projectability, SpreadCarriesAnEdgeItsRadiusFar) {
  TableMap m = uniform_map(40, 30, 200);
  for (int r = 0; r < 30; ++r)
    for (int c = 20; c < 40; ++c) m.color(r, c) = cv::Vec3b(100, 100, 100);
  ProjectabilityConfig cfg = plain();
  cfg.color_spread = 0.004f;  // 2 cells
  const ProjectabilityMap p = compute_projectability(m, {}, cfg);
  EXPECT_EQ(p.smooth(10, 17), 200);  // 2 cells left of the edge column 19
  EXPECT_EQ(p.smooth(10, 22), 200);  // 2 cells right of column 20
  EXPECT_EQ(p.smooth(10, 16), 0);
  EXPECT_EQ(p.smooth(10, 23), 0);
}

TEST(Projectability, LightnessIsInvertedNormalisedThresholded) {
  TableMap m = uniform_map(30, 30, 250);
  // A black patch, a mid-grey patch and a light patch above the threshold.
  m.color(cv::Rect(0, 0, 10, 10)).setTo(cv::Vec3b(0, 0, 0));
  m.color(cv::Rect(10, 0, 10, 10)).setTo(cv::Vec3b(75, 75, 75));
  m.color(cv::Rect(20, 0, 10, 10)).setTo(cv::Vec3b(160, 160, 160));
  const ProjectabilityConfig cfg = plain();  // white 250, threshold 0.6 → knee at grey 150
  const ProjectabilityMap p = compute_projectability(m, {}, cfg);
  EXPECT_EQ(p.light(5, 5), 255);  // black: 255 (1 - 0/150)
  EXPECT_EQ(p.light(5, 15), 128);  // 255 · (1 - 75/150) = 127.5 → 128
  EXPECT_EQ(p.light(5, 25), 0);    // 160 > 150: fully light
  EXPECT_EQ(p.light(20, 20), 0);   // white
  // P = C + L + D + U: inside the black patch, away from its border, only L counts.
  EXPECT_EQ(p.P(4, 4), 255);
  EXPECT_EQ(p.P(20, 20), 0);
  // Grey uses the luma weights 0.299 R + 0.587 G + 0.114 B: pure red 255 → 76.2 → L = 255·(1 - 76/150) = 125.8.
  TableMap red = uniform_map(10, 10, 0);
  red.color.setTo(cv::Vec3b(255, 0, 0));
  EXPECT_EQ(compute_projectability(red, {}, cfg).light(5, 5), 126);
}

TEST(Projectability, AutomaticWhiteLevelIsThePercentileOfTheSeenCells) {
  TableMap m = uniform_map(100, 10, 200);
  m.color(cv::Rect(0, 0, 50, 10)).setTo(cv::Vec3b(100, 100, 100));
  // Unseen cells are black in the map and must not count.
  m.seen(cv::Rect(0, 0, 10, 10)).setTo(0);
  m.color(cv::Rect(0, 0, 10, 10)).setTo(cv::Vec3b(0, 0, 0));
  ProjectabilityConfig cfg = plain();
  cfg.white_level = 0;
  cfg.white_percentile = 0.5f;  // 400 of 900 seen cells are 100, 500 are 200: the median is 200
  const ProjectabilityMap p = compute_projectability(m, {}, cfg);
  EXPECT_FLOAT_EQ(p.white_level, 200.0f);
  EXPECT_EQ(p.light(5, 30), 43);  // 255 · (1 - 100/120) = 42.5 → 43
  EXPECT_EQ(p.P(5, 5), 255);      // unseen
}

TEST(Projectability, DepthStepGivesTheSobelMagnitudeComputedByHand) {
  TableMap m = uniform_map(40, 30, 250);
  for (int r = 0; r < 30; ++r)
    for (int c = 20; c < 40; ++c) m.height(r, c) = 0.01f;  // a 1 cm step
  const ProjectabilityConfig cfg = plain();  // depth_step_full 2 cm
  const ProjectabilityMap p = compute_projectability(m, {}, cfg);
  // Sobel/4 = 0.01 m at columns 19 and 20 → D = 255 · 0.01 / 0.02 = 127.5 → 128 (float rounding
  // of 0.01 may give 127): ±1.
  EXPECT_NEAR(p.depth(10, 19), 128, 1);
  EXPECT_NEAR(p.depth(10, 20), 128, 1);
  EXPECT_EQ(p.depth(10, 17), 0);
  EXPECT_EQ(p.depth(10, 22), 0);
  // Unknown height → depth_missing.
  m.height(5, 5) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(compute_projectability(m, {}, cfg).depth(5, 5), 128);
}

TEST(Projectability, WeightsAndUserMaskAdd) {
  TableMap m = uniform_map(30, 30, 250);
  m.color(cv::Rect(0, 0, 10, 10)).setTo(cv::Vec3b(75, 75, 75));  // L = 128 inside
  cv::Mat1b user = cv::Mat1b::zeros(30, 30);
  user(cv::Rect(0, 0, 30, 5)).setTo(40);
  ProjectabilityConfig cfg = plain();
  cfg.w_light = 0.5f;
  cfg.w_user = 2.0f;
  const ProjectabilityMap p = compute_projectability(m, user, cfg);
  EXPECT_EQ(p.user(2, 2), 40);
  EXPECT_EQ(p.P(2, 4), 144);   // 0.5 · 128 + 2 · 40 = 144
  EXPECT_EQ(p.P(7, 4), 64);    // 0.5 · 128
  EXPECT_EQ(p.P(2, 25), 80);   // 2 · 40
  EXPECT_EQ(p.P(20, 25), 0);
  cfg.w_user = 10;
  EXPECT_EQ(compute_projectability(m, user, cfg).P(2, 25), 255);  // clamped
}

TEST(Projectability, BadInputIsAClearError) {
  TableMap m = uniform_map(30, 20, 250);
  const cv::Mat1b wrong(10, 10, std::uint8_t(0));
  try {
    compute_projectability(m, wrong);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("user mask is 10x10, the grid 30x20"), std::string::npos) << e.what();
  }
  TableMap bad = m;
  bad.height = cv::Mat1f::zeros(5, 5);
  EXPECT_THROW(compute_projectability(bad, {}), InputError);
  TableMap empty;
  EXPECT_THROW(compute_projectability(empty, {}), InputError);
  bad = m;
  bad.color.release();
  try {
    compute_projectability(bad, {});
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("colour image is empty"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace flowput::surface
