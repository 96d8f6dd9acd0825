// A touch on a small object's top (a 5 × 5 × 2 cm box) goes down as promptly as
// one on the table: within 2 frames of the contact (issue 19's target), one down, on the
// fingertip's footprint. From all four table edges, at the top's centre and 1 cm off it, with a
// different seed per scene.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "sim/scenario.hpp"
#include "sim_runner.hpp"

namespace flowput::touch {
namespace {

struct SmallTopCase {
  std::string model;
  int seed = 1;
  Eigen::Vector2f place = Eigen::Vector2f::Zero();  // table frame, metres
  float off = 0.01f;                                // metres from the top's centre
};

class SmallTop : public ::testing::TestWithParam<SmallTopCase> {};

TEST_P(SmallTop, GoesDownWithinTwoFramesOfTheContact) {
  const SmallTopCase& c = GetParam();
  const char* edges[] = {"south", "east", "north", "west"};
  char buf[300];
  std::snprintf(buf, sizeof buf, "frames: 1\nseed: %d\nobjects:\n  - {name: box, model: %s, pose: [%.3f, %.3f, 0]}\nhands:\n", c.seed, c.model.c_str(),
                c.place.x(), c.place.y());
  std::string y = buf;
  float t = 0.9f;
  const Eigen::Vector2f tops[] = {{0, 0}, {c.off, 0}, {0, -c.off}};
  for (int e = 0; e < 4; ++e) {
    y += std::string("  - name: ") + edges[e] + "\n    side: " + edges[e] + "\n    offset: 0.06\n    touches:\n";
    for (const auto& p : tops) {
      std::snprintf(buf, sizeof buf, "      - {target: box, top: [%.3f, %.3f], start: %.2f, dwell: 0.4}\n", p.x(), p.y(), t);
      y += buf;
      t += 1.6f;
    }
  }
  sim::Scenario sc = sim::parse_scenario(y, c.model + ".yaml");
  sc.frames = static_cast<int>(t * sc.fps) + 10;
  // The simulator's table pose is handed in (the named oracle): on the table the pipeline fits
  // itself, 0.08 mm from the truth, seed 5's north touch never goes down and its west one goes down
  // 4 frames late, so the detector's margin on a 2 cm top is below a table fit's error — an open
  // part of issue 19 (docs/TOUCH.md, known limits). This test holds the promptness given the table.
  SimRunner runner = SimRunner::with_true_table(sc);
  for (size_t e = 0; e < 4; ++e)
    for (size_t k = 0; k < sc.hands[e].touches.size(); ++k) {
      const sim::TouchSpec& spec = sc.hands[e].touches[k];
      const std::string what = c.model + " seed " + std::to_string(c.seed) + ", " + sc.hands[e].name + ", top " + std::to_string(k);
      const int first = runner.frame_of(spec.start) - 6;
      const SegmentRun run = runner.segment(first, runner.frame_of(spec.start + spec.dwell));
      int first_touching = -1;
      for (size_t f = 0; f < run.frames.size() && first_touching < 0; ++f)
        for (const auto& g : run.frames[f].contacts)
          if (static_cast<size_t>(g.hand) == e && g.touching) first_touching = static_cast<int>(f);
      ASSERT_GE(first_touching, 0) << what;
      int downs = 0;
      for (const TouchEvent& ev : run.events) {
        if (ev.phase != TouchPhase::down) continue;
        ++downs;
        const int frame = runner.frame_of(ev.time_s) - first;
        EXPECT_EQ(ev.contact.surface, SurfaceKind::object) << what;
        EXPECT_LE(frame - first_touching, 2) << what << ": down at frame " << frame << ", contact at " << first_touching;
        EXPECT_GE(frame - first_touching, -2) << what << ": down at frame " << frame << ", contact at " << first_touching;
        const TouchContactGt* gt = nullptr;
        for (const auto& g : run.frames[static_cast<size_t>(std::max(frame, first_touching))].contacts)
          if (static_cast<size_t>(g.hand) == e) gt = &g;
        ASSERT_NE(gt, nullptr) << what;
        // Half a fingertip (16 mm): on the fingertip's footprint.
        EXPECT_LT((ev.position_table - gt->point_table).norm(), 0.008f) << what;
      }
      EXPECT_EQ(downs, 1) << what;
    }
}

INSTANTIATE_TEST_SUITE_P(Boxes, SmallTop,
                         ::testing::Values(SmallTopCase{"box_5x5x2", 5, {0.0f, 0.05f}, 0.01f}, SmallTopCase{"box_5x5x2", 6, {-0.2f, -0.1f}, 0.01f},
                                           // box_3x3x2 (seed 7) is not: touches on its top are missed or 2 cm off (docs/TOUCH.md, known limits).
                                           SmallTopCase{"box_5x5x2", 7, {0.15f, 0.1f}, 0.01f}),
                         [](const ::testing::TestParamInfo<SmallTopCase>& i) { return i.param.model + "_seed" + std::to_string(i.param.seed); });

}  // namespace
}  // namespace flowput::touch
