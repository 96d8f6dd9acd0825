// Interference (§5.1.5) in the simulator, both halves:
//  (a) content projected on a white table: the colour camera sees it, a map computed afresh
//      turns bad under it, the cached map stays as it was;
//  (b) a document appearing under projected content: the IR image (blind to the projector) sees
//      it, and the cached map turns bad there within one frame.
// The simulator's clutter is static, so (b) runs two scenarios that differ only in the document
// and switches from one to the other between two frames: a document put down between two frames
// (33 ms), the hardest case for a detector (no gradual slide to give warning).
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.hpp"
#include "learned_table.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"
#include "surface/projectability_cache.hpp"

namespace flowput::surface {
namespace {

const char* kWhite = R"(
name: white_projected
frames: 20
table: {size: [1.6, 1.0], base: white}
)";
const char* kWhiteWithDocument = R"(
name: white_projected_document
frames: 20
table:
  size: [1.6, 1.0]
  base: white
  items:
    - {kind: document, centre: [0.12, -0.02], angle_deg: 0, size: [0.148, 0.21]}
)";

// The projected panel, table frame (metres): x0, y0, x1, y1.
constexpr float kPanel[4] = {-0.02f, -0.15f, 0.26f, 0.11f};

// A UI panel in projector pixels: a lit rectangle on the table with dark text bars (4 mm every
// 8 mm) and a red block, black (nothing projected) elsewhere.
ColorImage panel_image(const sim::Simulator& s) {
  const CameraModel& pc = s.projector_camera();
  const Pose& T = s.T_table_projector();
  ColorImage img(pc.width, pc.height, Rgb8{0, 0, 0});
  for (int v = 0; v < pc.height; ++v)
    for (int u = 0; u < pc.width; ++u) {
      const Eigen::Vector3f d = T.linear() * pc.pixel_ray(u, v).cast<float>();
      const Eigen::Vector3f o = T.translation();
      if (d.z() >= 0) continue;
      const Eigen::Vector3f p = o + d * (-o.z() / d.z());
      if (p.x() < kPanel[0] || p.x() > kPanel[2] || p.y() < kPanel[1] || p.y() > kPanel[3]) continue;
      const bool bar = std::fmod(p.y() - kPanel[1], 0.008f) < 0.004f && p.x() < 0.2f;
      const bool red = p.x() > 0.2f && p.y() < 0.0f;
      img.at(u, v) = red ? Rgb8{255, 30, 30} : bar ? Rgb8{20, 20, 20} : Rgb8{230, 230, 230};
    }
  return img;
}

// Mean of P over the cells of a table rectangle.
double mean_over(const cv::Mat1b& P, const TableGrid& g, float x0, float y0, float x1, float y1) {
  double sum = 0;
  int n = 0;
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      const Eigen::Vector2f p = g.centre(c, r);
      if (p.x() < x0 || p.x() > x1 || p.y() < y0 || p.y() > y1) continue;
      sum += P(r, c), ++n;
    }
  return n ? sum / n : 0;
}

// The maps above the table as perception models it from frames 20–29 (after the frames the tests
// use; depth is blind to the projector), not above the simulator's true plane.
struct Rig {
  sim::Simulator sim;
  TableGrid grid = TableGrid::covering(-0.1f, -0.25f, 0.35f, 0.2f);
  testing::LearnedTable table;
  TableMapper mapper;
  explicit Rig(const char* yaml)
      : sim(sim::parse_scenario(yaml, "interference")),
        table(testing::learn_table(sim, 10, 20)),
        mapper(grid, sim.depth_camera(), table.T_table_camera) {}
  TableMap map(int frame) {
    const BopFrame f = sim.frame(frame);
    return mapper.build(f.depth, f.rgb, f.ir, table.model.heights());
  }
};

TEST(Interference, ProjectedContentLeavesTheCachedMapUnchanged) {
  Rig rig(kWhite);
  ProjectabilityCache cache;
  const ProjectabilityConfig pcfg;
  // Frame 0: nothing projected; the clean map.
  const TableMap m0 = rig.map(0);
  const cv::Mat1b P0 = cache.update(m0, {}).P.clone();
  const ColorImage panel = panel_image(rig.sim);
  rig.sim.set_projector_image(panel);
  const cv::Mat1b mask = projector_footprint(rig.grid, rig.sim.projector_camera(), rig.sim.T_table_projector(), panel);
  ASSERT_GT(cv::countNonZero(mask), 10000);
  // Inside the panel, 2 cm in from its edge (the cache's 1 cm margin and the C spread stay out).
  const float x0 = kPanel[0] + 0.02f, y0 = kPanel[1] + 0.02f, x1 = kPanel[2] - 0.02f, y1 = kPanel[3] - 0.02f;
  const double clean = mean_over(P0, rig.grid, x0, y0, x1, y1);
  EXPECT_LT(clean, 40) << "the bare white table is good";
  for (int k = 1; k <= 5; ++k) {
    const TableMap m = rig.map(k);
    const double fresh = mean_over(compute_projectability(m, {}, pcfg).P, rig.grid, x0, y0, x1, y1);
    const ProjectabilityMap& cached = cache.update(m, mask);
    // Without the cache the map chases its own tail: the projected bars and the red block make the
    // panel's area markedly worse (measured ≈ +40 on average; 25 is far above frame noise, < 2).
    EXPECT_GT(fresh - clean, 25) << "frame " << k;
    // With it, the panel's area stays as it was: only D (fresh depth noise) and the colour noise
    // of the cells refreshed beside the panel differ — within 2 of the clean mean.
    EXPECT_NEAR(mean_over(cached.P, rig.grid, x0, y0, x1, y1), clean, 2.0) << "frame " << k;
    EXPECT_EQ(cache.stats().stale, 0) << "IR is blind to the projector: nothing changed";
    EXPECT_GT(cache.stats().kept, 10000);
  }
}

TEST(Interference, DocumentUnderProjectionIsNoticedThroughIr) {
  Rig before(kWhite), after(kWhiteWithDocument);
  const ColorImage panel = panel_image(before.sim);
  const cv::Mat1b mask = projector_footprint(before.grid, before.sim.projector_camera(), before.sim.T_table_projector(), panel);
  // The document's interior (1.5 cm in from its edge: its 2 cm margins are plain paper).
  const float x0 = 0.12f - 0.074f + 0.02f, x1 = 0.12f + 0.074f - 0.02f, y0 = -0.02f - 0.105f + 0.02f, y1 = -0.02f + 0.105f - 0.02f;
  for (const bool watch_ir : {true, false}) {
    ProjectabilityCacheConfig cfg;
    if (!watch_ir) cfg.ir_change_ratio = 1e9f;  // the counterfactual: a cache that never looks at IR
    ProjectabilityCache cache(cfg);
    before.sim.set_projector_image({});
    after.sim.set_projector_image({});
    cache.update(before.map(0), {});
    before.sim.set_projector_image(panel);
    after.sim.set_projector_image(panel);
    for (int k = 1; k <= 3; ++k) {
      const double p = mean_over(cache.update(before.map(k), mask).P, before.grid, x0, y0, x1, y1);
      EXPECT_LT(p, 40) << "frame " << k << ": bare white table under the panel";
      EXPECT_EQ(cache.stats().stale, 0);
    }
    // Frame 4 on: the document lies under the panel.
    int noticed = -1;
    for (int k = 4; k <= 7; ++k) {
      const double p = mean_over(cache.update(after.map(k), mask).P, after.grid, x0, y0, x1, y1);
      if (noticed < 0 && p > 100) noticed = k;
    }
    if (watch_ir) {
      // Noticed in the first frame that shows the document (a block needs 5 % of its cells to
      // change by 25 % in IR; the text's toner changes ≈ 30 % of them by ≈ 90 %).
      EXPECT_EQ(noticed, 4);
      // Stale: the printed part (0.108 × 0.17 m inside the 2 cm margins ≈ 4600 cells) in whole blocks;
      // the plain paper margins barely differ from the white table in IR (225 vs 235).
      EXPECT_GT(cache.stats().stale, 3000);
      // The element moves off (nothing projected any more): the clean colour confirms the document.
      after.sim.set_projector_image({});
      const double p = mean_over(cache.update(after.map(8), {}).P, after.grid, x0, y0, x1, y1);
      EXPECT_GT(p, 100);
      EXPECT_EQ(cache.stats().stale, 0);
    } else {
      EXPECT_EQ(noticed, -1) << "without the IR watch the document stays unnoticed under the projection";
    }
  }
}

TEST(Interference, BadInputIsAClearError) {
  TableMap m;
  m.grid = TableGrid::covering(0, 0, 0.02f, 0.02f);
  m.color = cv::Mat3b::zeros(10, 10);
  m.ir = cv::Mat1f::zeros(10, 10);
  m.height = cv::Mat1f::zeros(10, 10);
  m.seen = cv::Mat1b::zeros(10, 10);
  ProjectabilityCache cache;
  try {
    cache.update(m, cv::Mat1b::zeros(4, 4));
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("projected mask is 4x4, the grid 10x10"), std::string::npos) << e.what();
  }
  EXPECT_THROW(cache.update(TableMap{}, {}), InputError);
}

}  // namespace
}  // namespace flowput::surface
