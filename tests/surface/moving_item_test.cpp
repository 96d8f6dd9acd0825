// The simulator's moving texture items (TableTextureSpec::Item::path, used for the slid document
// of the interference test): the table map shows the document where the simulator's ground truth
// says it is at each frame, the place it left is bare table again, and a scenario without moving
// items is untouched (its table texture has every item baked in).
#include <gtest/gtest.h>

#include "core/error.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"
#include "surface/table_map.hpp"

using namespace flowput;
using namespace flowput::surface;

namespace {

const char* kSliding =
    "name: sliding\nframes: 40\ntable:\n  size: [1.6, 1.0]\n  base: white\n  items:\n"
    "    - {kind: document, size: [0.148, 0.21], path: {waypoints: [[0.2, 0.0], [-0.1, 0.0]], speed: 0.3, start: 0.1}}\n";

// Share of the map's seen cells within a table-frame box whose IR is below `below` (ink).
double dark_share(const TableMap& m, float x0, float y0, float x1, float y1, float below) {
  int dark = 0, n = 0;
  for (int r = 0; r < m.grid.rows; ++r)
    for (int c = 0; c < m.grid.cols; ++c) {
      const Eigen::Vector2f p = m.grid.centre(c, r);
      if (p.x() < x0 || p.x() > x1 || p.y() < y0 || p.y() > y1 || !m.seen(r, c)) continue;
      dark += m.ir(r, c) < below, ++n;
    }
  return n ? static_cast<double>(dark) / n : 0;
}

}  // namespace

TEST(MovingItem, TheMapShowsTheDocumentWhereTheGroundTruthSays) {
  sim::Simulator s(sim::parse_scenario(kSliding, "sliding"));
  const TableGrid grid = TableGrid::covering(-0.25f, -0.15f, 0.3f, 0.15f);
  TableMapper mapper(grid, s.depth_camera(), s.T_table_camera());
  const double fps = s.scenario().fps;
  // Frame 0: waiting at the first waypoint; frame 36: 1.1 s after the start, at its end (1 s of travel).
  const Eigen::Vector3f q0 = s.state_at(0).texture_items.at(0), q1 = s.state_at(36 / fps).texture_items.at(0);
  EXPECT_NEAR(q0.x(), 0.2f, 1e-5f);
  EXPECT_NEAR(q1.x(), -0.1f, 1e-5f);
  const BopFrame f0 = s.frame(0), f1 = s.frame(36);
  const TableMap m0 = mapper.build(f0.depth, f0.rgb, f0.ir), m1 = mapper.build(f1.depth, f1.rgb, f1.ir);
  // The printed part (inside the ≈ 1.8 cm margin): the toner absorbs IR (ink ≈ 25 against
  // paper ≈ 235 and the white table ≈ 225), so cells darker than 70 % of the bare table's IR are
  // ink; the table's IR noise is ≈ 1 % and its fall-off over this area a few %, so bare table has
  // none of them.
  const float hx = 0.074f - 0.02f, hy = 0.105f - 0.02f;
  double bare = 0;
  {
    int n = 0;
    for (int r = 0; r < m0.grid.rows; ++r)
      for (int c = 0; c < m0.grid.cols; ++c)
        if (m0.seen(r, c) && m0.grid.centre(c, r).x() < 0.0f) bare += m0.ir(r, c), ++n;  // west half: bare at frame 0
    bare /= n;
  }
  const float ink = static_cast<float>(0.7 * bare);
  EXPECT_EQ(dark_share(m0, -0.1f - hx, -hy, -0.1f + hx, hy, ink), 0.0);  // where it will be: bare at frame 0
  EXPECT_GT(dark_share(m0, 0.2f - hx, -hy, 0.2f + hx, hy, ink), 0.02);   // where it waits
  EXPECT_GT(dark_share(m1, -0.1f - hx, -hy, -0.1f + hx, hy, ink), 0.02); // where it arrived
  EXPECT_EQ(dark_share(m1, 0.2f - hx, -hy, 0.2f + hx, hy, ink), 0.0);    // the place it left: bare again
}

TEST(MovingItem, BadPathsAreRejectedNamingTheKey) {
  const char* preset =
      "name: bad\ntable:\n  items:\n    - {kind: document, path: {preset: paper_215cm}}\n";
  try {
    sim::parse_scenario(preset, "bad");
    FAIL() << "a preset path on an item was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("path"), std::string::npos) << e.what();
  }
  const char* one = "name: bad\ntable:\n  items:\n    - {kind: document, path: {waypoints: [[0, 0]]}}\n";
  EXPECT_THROW(sim::parse_scenario(one, "bad"), InputError);
}
