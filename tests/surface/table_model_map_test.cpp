// The table map above perception's per-pixel table model on the real_desk preset (a sagging,
// warped table, the camera's fixed bias field, warm-up drift and mount tilt, multipath, dark
// materials: sim/desk_errors.hpp), against the simulator's ground truth: the true table top
// (Simulator::table_top_height) and the boxes' true tops. Nothing of the truth is handed to the
// map: the table model is learned from the scene's own first ten frames, starting from the
// recorded table pose (true half an hour before frame 0, the preset's drift since), as
// perception does. Each seed draws another bias field and warp. The same frame mapped above
// the recorded plane alone (what the map did before the table model) fails each claim: shown
// beside it, so that the test is seen to tell the two apart.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "learned_table.hpp"
#include "sim/scenario.hpp"
#include "surface/projectability.hpp"
#include "surface/table_map.hpp"

namespace flowput::surface {
namespace {

std::string scene(int seed, const char* preset) {
  return "name: two_boxes_desk\nseed: " + std::to_string(seed) + "\nframes: 20\ncamera: {noise: {preset: " + preset +
         "}}\ntable: {size: [1.6, 1.0], base: wood}\nobjects:\n"
         "  - {name: big, model: box_10x6x3, pose: [0.20, -0.10, 30], color: [200, 40, 40]}\n"
         "  - {name: small, model: box_5x5x2, pose: [-0.30, 0.15, -15], color: [40, 40, 200]}\n";
}

struct Box {
  float x, y, yaw_deg, hx, hy, h;
};
constexpr Box kBoxes[] = {{0.20f, -0.10f, 30, 0.05f, 0.03f, 0.03f}, {-0.30f, 0.15f, -15, 0.025f, 0.025f, 0.02f}};

// Is table point p within the box's rectangle grown by `margin` metres (negative: shrunk)?
bool in_box(const Eigen::Vector2f& p, const Box& b, float margin) {
  const float a = b.yaw_deg * static_cast<float>(M_PI) / 180.0f;
  const Eigen::Vector2f d = p - Eigen::Vector2f(b.x, b.y);
  const float u = std::cos(a) * d.x() + std::sin(a) * d.y(), v = -std::sin(a) * d.x() + std::cos(a) * d.y();
  return std::abs(u) <= b.hx + margin && std::abs(v) <= b.hy + margin;
}

// The bare table in the camera's good view: farther than 3 cm from both boxes (their multipath
// and shadows), |x| < 0.55 m, |y| < 0.42 m.
bool bare(const Eigen::Vector2f& p) {
  if (std::abs(p.x()) > 0.55f || std::abs(p.y()) > 0.42f) return false;
  for (const Box& b : kBoxes)
    if (in_box(p, b, 0.03f)) return false;
  return true;
}

const TableGrid kGrid = TableGrid::covering(-0.6f, -0.45f, 0.6f, 0.45f, 0.004f);

struct BareStats {
  int cells = 0;        // bare cells
  int lost = 0;         // of them not seen, without height or outside the ground band
  double worst_block = 0;  // metres: the largest |mean height| of a 5 cm block of bare cells
  int bad = 0;          // bare cells with P ≥ 64 (max_space's default threshold: not free)
};

BareStats bare_stats(const TableMap& m, float ground_band) {
  const ProjectabilityMap pm = compute_projectability(m, {});
  BareStats s;
  constexpr float kBlock = 0.05f;
  const int bx = static_cast<int>(std::ceil(1.2f / kBlock)), by = static_cast<int>(std::ceil(0.9f / kBlock));
  std::vector<double> sum(static_cast<size_t>(bx) * by, 0);
  std::vector<int> n(sum.size(), 0);
  for (int r = 0; r < kGrid.rows; ++r)
    for (int c = 0; c < kGrid.cols; ++c) {
      const Eigen::Vector2f p = kGrid.centre(c, r);
      if (!bare(p)) continue;
      ++s.cells;
      const float h = m.height(r, c);
      if (!m.seen(r, c) || !(std::abs(h) <= ground_band)) {
        ++s.lost;
        continue;
      }
      s.bad += pm.P(r, c) >= 64;
      const size_t b = static_cast<size_t>(std::clamp(static_cast<int>((p.x() - kGrid.x_min) / kBlock), 0, bx - 1) +
                                           bx * std::clamp(static_cast<int>((p.y() - kGrid.y_min) / kBlock), 0, by - 1));
      sum[b] += h, ++n[b];
    }
  for (size_t b = 0; b < sum.size(); ++b)
    if (n[b] > 50) s.worst_block = std::max(s.worst_block, std::abs(sum[b] / n[b]));
  return s;
}

// Median of (map height − true height above the true table) over the boxes' tops (6 mm in from
// their edges). The truth: the box's height less the table top's own height under it.
double top_error(const TableMap& m, const sim::Simulator& sim) {
  std::vector<double> e;
  for (const Box& b : kBoxes)
    for (int r = 0; r < kGrid.rows; ++r)
      for (int c = 0; c < kGrid.cols; ++c) {
        const Eigen::Vector2f p = kGrid.centre(c, r);
        const float h = m.height(r, c);
        if (in_box(p, b, -0.006f) && h == h) e.push_back(h - (b.h - sim.table_top_height(p.x(), p.y())));
      }
  if (e.empty()) return 1e9;
  std::nth_element(e.begin(), e.begin() + static_cast<long>(e.size() / 2), e.end());
  return e[e.size() / 2];
}

TEST(TableModelMap, WarpedBiasedDriftedTableReadsAsFlatBareTable) {
  const TableMapConfig cfg;
  for (const int seed : {1, 7, 23}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const sim::Simulator desk(sim::parse_scenario(scene(seed, "real_desk"), "real_desk"));
    const sim::Simulator ideal(sim::parse_scenario(scene(seed, "kinect_v2"), "kinect_v2"));
    const testing::LearnedTable table = testing::learn_table(desk);
    const BopFrame f = desk.frame(12), fi = ideal.frame(12);
    const TableMap above_model =
        build_table_map(kGrid, f.depth, f.rgb, f.ir, desk.depth_camera(), table.T_table_camera, cfg, table.model.heights());
    const TableMap above_plane = build_table_map(kGrid, f.depth, f.rgb, f.ir, desk.depth_camera(), desk.T_table_camera(), cfg);
    const TableMap on_ideal = build_table_map(kGrid, fi.depth, fi.rgb, fi.ir, ideal.depth_camera(), ideal.T_table_camera(), cfg);
    const BareStats m = bare_stats(above_model, cfg.ground_band), p = bare_stats(above_plane, cfg.ground_band),
                    i = bare_stats(on_ideal, cfg.ground_band);
    ASSERT_GT(m.cells, 40000);

    // Every bare cell is seen as table, within the ground band. Above the plane the sag and the
    // drift put the table up to ~6 mm under it, and its far parts (the bias bowl's corners) read
    // as floor: hundreds to thousands of cells lost (measured 657–2379 over these seeds).
    EXPECT_EQ(m.lost, 0);
    EXPECT_GT(p.lost, 100) << "the plane alone should lose the sagging table";

    // Flat: the mean height of every 5 cm block of bare table is the truth (0 above the table)
    // within 1.5 mm. The model learned from 10 frames keeps some of the bias field's structure
    // finer than its 16-pixel cells where its Wiener factor is small (measured ≤ 1.0 mm; the
    // ideal table's blocks ≤ 0.9 mm from its 1 mm depth steps). Above the plane: 6.0–6.7 mm.
    EXPECT_LT(m.worst_block, 0.0015);
    EXPECT_GT(p.worst_block, 0.003);

    // Projectable as the ideal table is: the bare cells that are not free (P ≥ 64: the wood's
    // plank seams, its grain) at most 1.3 × the same scene's on an ideal Kinect v2 table
    // (measured 1.12–1.18 ×).
    // Above the plane 6–10 ×: the table read as floor (unseen, P = 255) and band edges.
    EXPECT_LE(m.bad, 1.3 * i.bad) << "ideal " << i.bad;
    EXPECT_GT(p.bad, 2 * i.bad);

    // The boxes' tops at their true height above the true table under them within 2.5 mm
    // (median over the top): a cell keeps the highest of its 2–3 pixels (the noise's upper tail,
    // σ ≈ 1.3 mm, 1 mm steps), and under a box the model is filled in from the table around it,
    // which multipath near the box's foot pushes back (3 mm at the corner): tops read
    // 1.5–1.8 mm high, the ideal table's 2.0–2.1 mm low. Above the plane: 4.2–5.5 mm low.
    EXPECT_LT(std::abs(top_error(above_model, desk)), 0.0025);
    EXPECT_GT(std::abs(top_error(above_plane, desk)), 0.003);
  }
}

}  // namespace
}  // namespace flowput::surface
