// docs/EXTENDING.md's C++ app (docs/examples/extending/tap_counter_app.hpp) in the closed loop on
// the simulated table: its buttons are laid out beside the objects, and the simulated finger
// pressing each button (wherever the layout put it) is counted by that button and no other.
#include <gtest/gtest.h>

#include "../../docs/examples/extending/tap_counter_app.hpp"
#include "apps/demo_loop.hpp"
#include "sim/scenario.hpp"

namespace flowput::apps {
namespace {

TEST(ExtendingApp, ButtonsAreLaidOutBesideTheObjectsAndEachCountsTheTapOnIt) {
  const sim::Scenario sc = sim::parse_scenario(
      "frames: 90\n"
      "objects:\n"
      "  - {name: car, model: toy_car, pose: [-0.16, 0.06, 15]}\n"
      "  - {name: relief, model: relief_map, pose: [0.17, 0.04, -10]}\n"
      "hands:\n"
      "  - {name: finger, side: north, offset: 0.1}\n",
      "extending_app.yaml");
  example::TapCounterApp app;
  DemoConfig cfg;
  cfg.view_width = 0;  // no seated user's view: the test checks what the app did
  cfg.element_touches.push_back({1.4, "taps-toy_car", {0.5f, 0.5f}, "finger", 0.3});
  cfg.element_touches.push_back({2.3, "taps-relief_map", {0.5f, 0.5f}, "finger", 0.3});
  // Only a missing GL context may skip; any other error fails.
  if (const std::string why = renderer_unavailable(); !why.empty()) GTEST_SKIP() << "no renderer here: " << why;
  DemoLoop loop(sc, app, cfg);
  std::map<std::string, int> shown_frames;
  while (!loop.done()) {
    const DemoFrame& f = loop.step();
    for (const char* id : {"taps-toy_car", "taps-relief_map"}) {
      const layout::PlacedElement* e = f.layout.find(id);
      if (!e || !e->visible()) continue;
      ++shown_frames[id];
      // Beside its object: the layout keeps an element near its anchor (the object's origin),
      // within the 8 × 5 cm button, the object's half-size (≤ 8 cm) and the leader line's reach.
      const size_t k = std::string(id) == "taps-toy_car" ? 0 : 1;
      const Eigen::Vector2f c = e->pose.centre();
      EXPECT_LT((c - f.truth.T_table_object[k].translation().head<2>()).norm(), 0.3f) << id << " frame " << f.index;
    }
  }
  // Shown from the first second on (recognition within it).
  EXPECT_GT(shown_frames["taps-toy_car"], 50);
  EXPECT_GT(shown_frames["taps-relief_map"], 50);
  // One press each, counted by the pressed button only.
  EXPECT_EQ(app.taps("taps-toy_car"), 1);
  EXPECT_EQ(app.taps("taps-relief_map"), 1);
  int tapped_events = 0;
  for (const DemoEvent& e : loop.events()) tapped_events += e.kind == "tapped";
  EXPECT_EQ(tapped_events, 2);
}

}  // namespace
}  // namespace flowput::apps
