// A resting finger's touch outlives the frames in which find_contacts drops its fingertip's area
// (a tip read too large, the body's end elsewhere, an arm cluster split: each seen in the random
// touch benchmark for a frame or two in the middle of a touch, each ending the touch and starting
// a second one), and still goes up soon after the lift-off. From the simulator's frames: the
// anatomical finger from all four table edges, two places each, two seeds; in every touch the
// contacts of two frames in the middle of its dwell are taken away. The bodies stay as perception
// found them, so the tracker sees the fingertip's points still there (TouchTrackerConfig::
// frames_to_up_unseen, lift_radius).
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "sim/scenario.hpp"
#include "sim_runner.hpp"

namespace flowput::touch {
namespace {

class TouchGap : public ::testing::TestWithParam<int> {};

TEST_P(TouchGap, TwoFramesWithoutTheContactNeitherEndTheTouchNorStartASecondOne) {
  const int seed = GetParam();
  const char* edges[] = {"south", "east", "north", "west"};
  const Eigen::Vector2f places[] = {{-0.08f, -0.06f}, {0.10f, 0.05f}};
  char buf[300];
  std::snprintf(buf, sizeof buf, "frames: 1\nseed: %d\nhands:\n", seed);
  std::string y = buf;
  float t = 0.9f;
  for (int e = 0; e < 4; ++e) {
    y += std::string("  - name: ") + edges[e] + "\n    side: " + edges[e] + "\n    offset: 0.06\n    shape: finger\n    touches:\n";
    for (const auto& p : places) {
      std::snprintf(buf, sizeof buf, "      - {target: table, top: [%.3f, %.3f], start: %.2f, dwell: 0.5}\n", p.x(), p.y(), t);
      y += buf;
      t += 1.6f;
    }
  }
  sim::Scenario sc = sim::parse_scenario(y, "touch_gap.yaml");
  sc.frames = static_cast<int>(t * sc.fps) + 10;
  SimRunner runner(sc, {}, true);
  int touches = 0;
  for (size_t e = 0; e < 4; ++e)
    for (size_t k = 0; k < sc.hands[e].touches.size(); ++k) {
      const sim::TouchSpec& spec = sc.hands[e].touches[k];
      const std::string what = "seed " + std::to_string(seed) + ", " + sc.hands[e].name + ", touch " + std::to_string(k);
      const int first = runner.frame_of(spec.start) - 6;
      const SegmentRun run = runner.segment(first, runner.frame_of(spec.start + spec.dwell + 0.6));
      int touch_first = -1, touch_last = -1;
      Eigen::Vector3f p_true = Eigen::Vector3f::Zero();
      for (size_t f = 0; f < run.frames.size(); ++f)
        for (const auto& g : run.frames[f].contacts)
          if (static_cast<size_t>(g.hand) == e && g.touching) {
            if (touch_first < 0) touch_first = static_cast<int>(f), p_true = g.point_table;
            touch_last = static_cast<int>(f);
          }
      ASSERT_GE(touch_first, 0) << what;
      // The two frames without a contact: in the middle of the dwell, after the down.
      const int gap = (touch_first + touch_last) / 2;
      TouchTracker tracker;
      int downs = 0, ups = 0, down_frame = -1, up_frame = -1;
      for (size_t f = 0; f < run.frames.size(); ++f) {
        const int fi = static_cast<int>(f);
        const std::vector<TouchContact> none;
        const bool dropped = fi == gap || fi == gap + 1;
        for (const TouchEvent& ev : tracker.update(dropped ? none : run.contacts[f], run.bodies[f], run.frames[f].timestamp_s)) {
          if ((ev.position_table - p_true).norm() > 0.03f) continue;  // another hand's (none here) or a curled finger's
          if (ev.phase == TouchPhase::down) ++downs, down_frame = down_frame < 0 ? fi : down_frame;
          if (ev.phase == TouchPhase::up) ++ups, up_frame = fi;
        }
      }
      if (down_frame < 0 || down_frame >= gap) continue;  // no touch to keep (a missed one: not this test's)
      ++touches;
      EXPECT_EQ(downs, 1) << what << ": one down (the contact was dropped in frames " << gap << "-" << gap + 1 << ")";
      ASSERT_GE(ups, 1) << what;
      // Up after the lift-off, not in the dropped frames; and within 0.3 s of it (the
      // simulator lifts the finger 6 cm along its direction over 0.3 s: its points leave the
      // fingertip's place within the first few frames).
      EXPECT_GT(up_frame, touch_last) << what;
      EXPECT_LE(up_frame, touch_last + 1 + runner.frame_of(0.3)) << what;
    }
  // Most of the eight touches go down before the gap (detection itself is tested elsewhere).
  EXPECT_GE(touches, 6) << "seed " << seed;
}

INSTANTIATE_TEST_SUITE_P(Seeds, TouchGap, ::testing::Values(3, 11));

}  // namespace
}  // namespace flowput::touch
