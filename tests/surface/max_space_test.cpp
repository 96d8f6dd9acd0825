// The maximum-space layer (§5.3) on synthetic maps with known obstacles, on a simulated cluttered
// table, and over time (hysteresis against flicker).
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>

#include "core/error.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"
#include "surface/max_space.hpp"
#include "surface/table_map.hpp"

namespace flowput::surface {
namespace {

ProjectabilityMap flat_map(int cols, int rows, std::uint8_t value) {
  ProjectabilityMap p;
  p.grid = TableGrid::covering(-cols * 0.001f, -rows * 0.001f, cols * 0.001f, rows * 0.001f);
  p.grid.cols = cols, p.grid.rows = rows;
  p.P = cv::Mat1b(rows, cols, value);
  return p;
}

std::vector<Eigen::Vector2f> square(float cx, float cy, float half) {
  return {{cx - half, cy - half}, {cx + half, cy - half}, {cx + half, cy + half}, {cx - half, cy + half}};
}

// The invariant: no cell deeper than `depth` cells inside bad surface (P ≥ limit) is in `mask`,
// except the footprint grown by its margin.
int deep_bad_cells_in(const cv::Mat1b& mask, const ProjectabilityMap& p, float limit, int depth, const cv::Mat1b& passable) {
  cv::Mat1b bad = p.P >= limit, core;
  cv::erode(bad, core, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * depth + 1, 2 * depth + 1)), cv::Point(-1, -1), 1,
            cv::BORDER_REPLICATE);
  cv::Mat1b hit = core & mask & ~passable;
  return cv::countNonZero(hit);
}

cv::Mat1b grown(const ProjectabilityMap& p, const std::vector<Eigen::Vector2f>& poly, float margin) {
  cv::Mat1b m = cv::Mat1b::zeros(p.grid.rows, p.grid.cols);
  std::vector<cv::Point> pts;
  for (const auto& q : poly) {
    const Eigen::Vector2f c = p.grid.to_cell(q);
    pts.emplace_back(int(std::floor(c.x())), int(std::floor(c.y())));
  }
  cv::fillPoly(m, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255));
  const int r = margin < 0 ? 1 : int(std::ceil(margin / p.grid.cell)) + 2;
  cv::dilate(m, m, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
  return m;
}

// Closing with 2 × 3×3 on cells 2 grid cells wide reaches 2 pooled = 4 grid cells into a bad
// area, plus one for the pooling's alignment: 5; 6 leaves a cell of slack.
constexpr int kDeep = 6;

TEST(MaxSpace, FillsAroundObstaclesAndStopsAtWalls) {
  ProjectabilityMap p = flat_map(400, 300, 10);  // 0.8 × 0.6 m, centred on the origin
  const TableGrid& g = p.grid;
  auto cell = [&](float x, float y) {
    const Eigen::Vector2f c = g.to_cell({x, y});
    return cv::Point(int(c.x()), int(c.y()));
  };
  // A ring-shaped wall (3 cells thick) of radius 15 cm around the origin; free beyond it.
  cv::circle(p.P, cell(0, 0), int(0.15f / g.cell), cv::Scalar(255), 3);
  // A big obstacle (6 × 6 cm) 3 cm right of the tangible, and a one-cell speck to its left.
  cv::rectangle(p.P, cell(0.055f, 0.03f), cell(0.115f, -0.03f), cv::Scalar(255), cv::FILLED);
  p.P(cell(-0.06f, 0.0f)) = 255;
  const auto foot = square(0, 0, 0.025f);
  MaxSpaceConfig cfg;
  cfg.max_reach = 0.3f;  // past the wall
  const MaxSpaceLayer L = compute_max_space(p, foot, cfg);
  ASSERT_TRUE(L.ok) << L.reason;
  const cv::Mat1b passable = grown(p, foot, cfg.footprint_margin);
  EXPECT_EQ(deep_bad_cells_in(L.region, p, cfg.threshold, kDeep, passable), 0);
  EXPECT_EQ(deep_bad_cells_in(L.clip_mask, p, cfg.threshold, kDeep, passable), 0);
  // Contains the footprint.
  cv::Mat1b fp = grown(p, foot, -1);  // the footprint grown by 1 cell only
  cv::erode(fp, fp, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
  EXPECT_EQ(cv::countNonZero(fp & ~L.region), 0);
  EXPECT_EQ(cv::countNonZero(fp & ~L.clip_mask), 0);
  // The clip mask lies inside the region.
  EXPECT_EQ(cv::countNonZero(L.clip_mask & ~L.region), 0);
  // The speck is closed over; nothing beyond the wall; the obstacle is a hole.
  EXPECT_EQ(L.region(cell(-0.06f, 0.0f)), 255);
  EXPECT_EQ(L.region(cell(0.0f, 0.2f)), 0);
  EXPECT_EQ(L.region(cell(-0.2f, -0.05f)), 0);
  EXPECT_EQ(L.region(cell(0.085f, 0.0f)), 0);
  EXPECT_EQ(L.region(cell(0.085f, 0.06f)), 255);  // beside it, within the wall
  // Area: the disc inside the wall (r ≈ 14.7 cm) minus the obstacle (6 × 6 cm) at most;
  // max-pooling to 4 mm cells grows every obstacle by up to one such cell (r 14.3 cm, obstacle
  // 6.8 cm) at least. The clip mask loses a further half cell along the outline (the contour runs
  // through the border cells' centres): at least 85 % of the region.
  const double region_area = cv::countNonZero(L.region) * double(g.cell) * g.cell;
  EXPECT_LE(region_area, M_PI * 0.147 * 0.147 - 0.06 * 0.06);
  EXPECT_GE(region_area, M_PI * 0.143 * 0.143 - 0.068 * 0.068);
  EXPECT_GT(L.area_m2, 0.85 * region_area);
  // One outer loop and the obstacle's hole; the speck's hole is closed, none smaller.
  int outer = 0, holes = 0;
  for (const auto& b : L.outline) (b.hole ? holes : outer)++;
  EXPECT_EQ(outer, 1);
  EXPECT_EQ(holes, 1);
  // Low complexity: a circle and a square need a few dozen vertices, not hundreds.
  for (const auto& poly : L.polygons) EXPECT_LT(poly.size(), 60u);
}

TEST(MaxSpace, OnTheSimulatedClutteredTable) {
  sim::Simulator s(sim::load_scenario(sim::resolve_scenario("cluttered_table")));
  const BopFrame f = s.frame(0);
  const TableMap m = build_table_map(TableGrid{}, f.depth, f.rgb, f.ir, s.depth_camera(), s.T_table_camera());
  const ProjectabilityMap p = compute_projectability(m, {});
  MaxSpace layer;
  // Each tangible's footprint: its model's top-view bounding box at its pose.
  const auto st = s.state_at(0);
  for (size_t k = 0; k < s.object_models().size(); ++k) {
    const auto b = s.object_models()[k].bounds();
    std::vector<Eigen::Vector2f> foot;
    for (const auto& q : {Eigen::Vector2f(b.min.x(), b.min.y()), Eigen::Vector2f(b.max.x(), b.min.y()),
                          Eigen::Vector2f(b.max.x(), b.max.y()), Eigen::Vector2f(b.min.x(), b.max.y())})
      foot.push_back((st.T_table_object[k] * Eigen::Vector3f(q.x(), q.y(), 0)).head<2>());
    layer.reset();
    const MaxSpaceLayer& L = layer.update(p, foot);
    ASSERT_TRUE(L.ok) << L.reason;
    const cv::Mat1b passable = grown(p, foot, MaxSpaceConfig{}.footprint_margin);
    EXPECT_EQ(deep_bad_cells_in(L.region, p, MaxSpaceConfig{}.threshold, kDeep, passable), 0) << "object " << k;
    EXPECT_GT(L.area_m2, 0.01) << "object " << k << ": some free table around it";
    cv::Mat1b fp = grown(p, foot, -1);
    cv::erode(fp, fp, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
    EXPECT_EQ(cv::countNonZero(fp & ~L.clip_mask), 0) << "object " << k;
  }
}

TEST(MaxSpace, HysteresisStopsTheBorderFlickering) {
  // A free area (P 30) up to column 150, a band of cells whose P flickers around the threshold
  // (64 ± 15, new every frame: camera noise), then bad surface (200).
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> noise(-15, 15);
  auto toggles = [&](float hysteresis) {
    MaxSpaceConfig cfg;
    cfg.hysteresis = hysteresis;
    MaxSpace layer(cfg);
    ProjectabilityMap p = flat_map(300, 200, 30);
    cv::Mat1b last;
    int changed = 0;
    for (int frame = 0; frame < 30; ++frame) {
      for (int r = 0; r < 200; ++r)
        for (int c = 150; c < 300; ++c) p.P(r, c) = c < 170 ? static_cast<std::uint8_t>(64 + noise(rng)) : 200;
      const MaxSpaceLayer& L = layer.update(p, square(-0.1f, 0.0f, 0.02f));
      // Flicker: cells that drop out of the region again (with hysteresis the region may still
      // grow into the noisy band, once, as its cells dip below the threshold).
      if (!last.empty()) changed += cv::countNonZero(last & ~L.region);
      last = L.region.clone();
      EXPECT_EQ(deep_bad_cells_in(L.region, p, cfg.threshold + cfg.hysteresis, kDeep, grown(p, square(-0.1f, 0.0f, 0.02f), 0.01f)), 0);
    }
    return changed;
  };
  const int without = toggles(0), with = toggles(16);
  EXPECT_GT(without, 300);  // the noisy band makes the border jump every frame (≈ 30 cells a frame)
  EXPECT_LT(with, without / 10) << "with " << with << " without " << without;
}

TEST(MaxSpace, BezierPassesThroughThePolygonsVertices) {
  const std::vector<Eigen::Vector2f> sq = square(0, 0, 1);
  const BezierLoop b = bezier_through(sq, 0.5f);
  ASSERT_EQ(b.points.size(), 12u);
  for (size_t i = 0; i < 4; ++i) EXPECT_TRUE(b.points[3 * i].isApprox(sq[i]));
  // Catmull–Rom handle at vertex 0 (-1, -1): tangent (p1 − p3)/2 = (1, -1)·... = ((1,-1) − (-1,1))/2 = (1, -1);
  // × 0.5 / 3 → (1/6, −1/6).
  EXPECT_TRUE(b.points[1].isApprox(Eigen::Vector2f(-1 + 1.0f / 6, -1 - 1.0f / 6)));
  // Smoothness 0 is the polygon itself: every sample lies on an edge.
  for (const auto& q : bezier_through(sq, 0.0f).sample(5))
    EXPECT_NEAR(std::max(std::abs(q.x()), std::abs(q.y())), 1.0f, 1e-5f);
}

TEST(MaxSpace, BadInputIsAClearErrorOrStatus) {
  ProjectabilityMap empty;
  EXPECT_THROW(compute_max_space(empty, square(0, 0, 0.02f)), InputError);
  ProjectabilityMap p = flat_map(100, 100, 10);
  MaxSpace layer;
  try {
    layer.update(p, cv::Mat1b::zeros(5, 5));
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("footprint mask is 5x5, the grid 100x100"), std::string::npos) << e.what();
  }
  const MaxSpaceLayer L = compute_max_space(p, square(5.0f, 5.0f, 0.02f));  // off the grid
  EXPECT_FALSE(L.ok);
  EXPECT_NE(L.reason.find("no cell"), std::string::npos);
  // A map bad everywhere: the layer is the footprint (and its margin) only.
  const MaxSpaceLayer bad = compute_max_space(flat_map(100, 100, 255), square(0, 0, 0.02f));
  EXPECT_TRUE(bad.ok);
  EXPECT_LT(bad.area_m2, 0.07 * 0.07);
}

}  // namespace
}  // namespace flowput::surface

