// The table map against the simulator's ground truth: objects land where their poses say, with
// their heights and colours; bare table is flat and seen; what the camera cannot see is not seen.
// The map is built above the table as perception models it from the scene's first frames
// (learned_table.hpp), whatever the noise preset: nothing of the simulator's true plane is handed
// in (table_model_map_test.cpp checks the table model's part on a warped, drifting desk).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/error.hpp"
#include "learned_table.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"
#include "surface/table_map.hpp"

namespace flowput::surface {
namespace {

const char* kScene = R"(
name: two_boxes
frames: 12
table: {size: [1.6, 1.0], base: wood}
objects:
  - {name: big, model: box_10x6x3, pose: [0.20, -0.10, 30], color: [200, 40, 40]}
  - {name: small, model: box_5x5x2, pose: [-0.30, 0.15, -15], color: [40, 40, 200]}
)";

// Signed distance-like test: is table point p inside the rectangle of half sizes (hx, hy) at
// (x, y, yaw), grown by `margin` metres (negative: shrunk)?
bool in_rect(const Eigen::Vector2f& p, float x, float y, float yaw_deg, float hx, float hy, float margin) {
  const float a = yaw_deg * static_cast<float>(M_PI) / 180.0f;
  const Eigen::Vector2f d = p - Eigen::Vector2f(x, y);
  const float u = std::cos(a) * d.x() + std::sin(a) * d.y();
  const float v = -std::sin(a) * d.x() + std::cos(a) * d.y();
  return std::abs(u) <= hx + margin && std::abs(v) <= hy + margin;
}

struct Box {
  float x, y, yaw, hx, hy, h;
};

// One simulator for the file (building one renders its static scene: ~2 s).
const sim::Simulator& simulator() {
  static const sim::Simulator s(sim::parse_scenario(kScene, "two_boxes"));
  return s;
}
const BopFrame& frame0() {
  static const BopFrame f = simulator().frame(0);
  return f;
}
// The table model learned from frames 0–9, and frame 11 (not one it learned from).
const testing::LearnedTable& learned() {
  static const testing::LearnedTable t = testing::learn_table(simulator());
  return t;
}
const BopFrame& frame11() {
  static const BopFrame f = simulator().frame(11);
  return f;
}

TEST(TableMap, ObjectsLandWhereTheirPosesSay) {
  const sim::Simulator& s = simulator();
  const BopFrame& f = frame11();
  const TableGrid grid;  // 1.6 × 1.0 m, 2 mm
  const TableMap m = build_table_map(grid, f.depth, f.rgb, f.ir, s.depth_camera(), learned().T_table_camera, {}, learned().model.heights());
  ASSERT_EQ(m.height.cols, grid.cols);
  ASSERT_EQ(m.height.rows, grid.rows);
  const Box boxes[] = {{0.20f, -0.10f, 30, 0.05f, 0.03f, 0.03f}, {-0.30f, 0.15f, -15, 0.025f, 0.025f, 0.02f}};
  for (const Box& b : boxes) {
    int inside = 0, inside_ok = 0, ring = 0, ring_ok = 0;
    double sx = 0, sy = 0;
    int elevated = 0;
    for (int r = 0; r < grid.rows; ++r)
      for (int c = 0; c < grid.cols; ++c) {
        const Eigen::Vector2f p = grid.centre(c, r);
        if ((p - Eigen::Vector2f(b.x, b.y)).norm() > 0.12f) continue;
        const float h = m.height(r, c);
        if (h > b.h / 2) ++elevated, sx += p.x(), sy += p.y();
        // Tolerances: 4 mm inside / 6 mm outside the edge = 2–3 cells, for the camera's 2.6 mm
        // pixels, the bilinear edge and the hole filling; the top's height within 6 mm (the
        // simulated Kinect v2's noise at 0.95 m is σ ≈ 1.3 mm with 1 mm steps, and a cell keeps the
        // highest of its splats, which picks the noise's upper tail). Inside, up to 1 % of the cells
        // may miss: the noise model's flying pixels and dropouts (as a real ToF camera's) reach a
        // few millimetres into the top.
        // The top's true height is above the true table under it (the real_desk preset's table
        // sags; the boxes stand at their poses). Outside, no cell reads as the top (within the
        // same 6 mm of it); a mixed pixel at the edge lies anywhere between table and top (its
        // depth is mixed: seen 15–22 mm up, 6–7 mm out from a 3 cm box on real_desk).
        const float top = b.h - s.table_top_height(p.x(), p.y());
        if (in_rect(p, b.x, b.y, b.yaw, b.hx, b.hy, -0.004f)) {
          ++inside;
          inside_ok += m.seen(r, c) && std::abs(h - top) < 0.006f;
        } else if (!in_rect(p, b.x, b.y, b.yaw, b.hx, b.hy, 0.006f)) {
          ++ring;
          ring_ok += !(std::abs(h - top) < 0.006f);  // bare table, a mixed pixel or not seen (shadow): never the top
        }
      }
    EXPECT_GT(inside, 100);
    EXPECT_GE(inside_ok, 0.99 * inside) << "box at " << b.x << ", " << b.y;
    EXPECT_EQ(ring_ok, ring) << "box at " << b.x << ", " << b.y;
    // The elevated cells' centroid is the pose's position within one cell.
    ASSERT_GT(elevated, 0);
    EXPECT_NEAR(sx / elevated, b.x, 0.002);
    EXPECT_NEAR(sy / elevated, b.y, 0.002);
    // The area of the top: the rectangle's, within 10 % (the edges' cells are half in, half out).
    EXPECT_NEAR(elevated * grid.cell * grid.cell, 4 * b.hx * b.hy, 0.1 * 4 * b.hx * b.hy);
  }
  // Colour of the tops: the object's (red, blue) lit by the room light, not the table under them.
  const Eigen::Vector2f red = grid.to_cell({0.20f, -0.10f}), blue = grid.to_cell({-0.30f, 0.15f});
  const cv::Vec3b cr = m.color(int(red.y()), int(red.x())), cb = m.color(int(blue.y()), int(blue.x()));
  EXPECT_GT(cr[0], 2 * cr[2]);
  EXPECT_GT(cb[2], 2 * cb[0]);
}

TEST(TableMap, BareTableIsFlatSeenAndFloorIsNot) {
  const sim::Simulator& s = simulator();
  const BopFrame& f = frame11();
  // A grid larger than the table (1.6 × 1.0 m): the floor past the north edge is not table.
  const TableGrid grid = TableGrid::covering(-0.3f, 0.3f, 0.3f, 0.6f);
  const TableMap m = build_table_map(grid, f.depth, f.rgb, f.ir, s.depth_camera(), learned().T_table_camera, {}, learned().model.heights());
  int table = 0, table_ok = 0, floor = 0, floor_seen = 0;
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.cols; ++c) {
      const Eigen::Vector2f p = grid.centre(c, r);
      if (p.y() < 0.48f) {
        ++table;
        // Within the 5 mm ground band and with the wood's colour and the IR of a surface.
        table_ok += m.seen(r, c) && std::abs(m.height(r, c)) < 0.008f && m.color(r, c)[0] > 80 && m.ir(r, c) > 100;
      } else if (p.y() > 0.51f && p.y() < 0.53f) {
        ++floor;
        floor_seen += m.seen(r, c) != 0;
      }
    }
  EXPECT_GT(table, 1000);
  EXPECT_EQ(table_ok, table);
  EXPECT_GT(floor, 100);
  EXPECT_EQ(floor_seen, 0);
}

TEST(TableMap, MapperReusedGivesTheSameMap) {
  const sim::Simulator& s = simulator();
  const BopFrame& f = frame0();
  const TableGrid grid = TableGrid::covering(0.0f, -0.3f, 0.4f, 0.1f);
  TableMapper mapper(grid, s.depth_camera(), s.T_table_camera());
  TableMap a, b;
  mapper.build(f.depth, f.rgb, f.ir, a);
  mapper.build(s.frame(1).depth, s.frame(1).rgb, s.frame(1).ir, b);  // other buffers' contents
  mapper.build(f.depth, f.rgb, f.ir, b);
  EXPECT_EQ(cv::norm(a.color, b.color, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(a.seen, b.seen, cv::NORM_INF), 0);
  cv::Mat1f ha = a.height.clone(), hb = b.height.clone();
  cv::patchNaNs(ha, -1), cv::patchNaNs(hb, -1);
  EXPECT_EQ(cv::norm(ha, hb, cv::NORM_INF), 0);
}

TEST(TableMap, BadInputIsAClearError) {
  const sim::Simulator& s = simulator();
  const BopFrame& f = frame0();
  const TableGrid grid = TableGrid::covering(0.0f, 0.0f, 0.1f, 0.1f);
  const CameraModel& cam = s.depth_camera();
  const Pose& T = s.T_table_camera();
  auto message = [&](auto&& fn) -> std::string {
    try {
      fn();
    } catch (const InputError& e) {
      return e.what();
    }
    return "no error";
  };
  EXPECT_NE(message([&] { build_table_map(grid, DepthImage(), f.rgb, f.ir, cam, T); }).find("depth image is empty"), std::string::npos);
  EXPECT_NE(message([&] { build_table_map(grid, f.depth, ColorImage(), f.ir, cam, T); }).find("colour image is empty"), std::string::npos);
  EXPECT_NE(message([&] { build_table_map(grid, f.depth, ColorImage(100, 80), f.ir, cam, T); }).find("colour image is 100x80, the camera 512x424"),
            std::string::npos);
  EXPECT_NE(message([&] { build_table_map(grid, DepthImage(10, 10), f.rgb, f.ir, cam, T); }).find("depth image is 10x10"), std::string::npos);
  EXPECT_NE(message([&] { build_table_map(grid, f.depth, f.rgb, IrImage(3, 3), cam, T); }).find("IR image is 3x3"), std::string::npos);
  TableGrid empty = grid;
  empty.cols = 0;
  EXPECT_NE(message([&] { build_table_map(empty, f.depth, f.rgb, f.ir, cam, T); }).find("empty table grid"), std::string::npos);
  const std::vector<float> small_model(100, 0.0f);  // a table model of another camera
  EXPECT_NE(message([&] { build_table_map(grid, f.depth, f.rgb, f.ir, cam, T, {}, small_model); })
                .find("the table model has 100 pixels, the camera 217088 (512x424)"),
            std::string::npos);
  // No IR is allowed: the IR map is NaN.
  const TableMap m = build_table_map(grid, f.depth, f.rgb, IrImage(), cam, T);
  EXPECT_TRUE(std::isnan(m.ir(10, 10)));
  EXPECT_EQ(m.seen(10, 10), 255);
}

}  // namespace
}  // namespace flowput::surface

