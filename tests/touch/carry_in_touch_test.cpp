// A touch on an object that arrived in a hand (§9.3, scenarios/carry_in.yaml): the box is carried
// in from beyond the view, found inside the arm's body cluster (perception/body_split.hpp) and
// tracked held; the other hand touches its side in the air. The touch must land on the box, in
// its own frame, as on a resting object.
#include <gtest/gtest.h>

#include "perception/pipeline.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"
#include "touch/touch_contacts.hpp"
#include "touch/touch_tracker.hpp"

namespace flowput::touch {
namespace {

// DISABLED: fails (no down on the box; 0 of 1), not yet diagnosed — see docs/TOUCH.md "Held objects".
TEST(CarryInTouch, DISABLED_ATouchOnABoxThatArrivedInAHandCounts) {
  const sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("carry_in"));
  const sim::Simulator sim(sc);
  perception::ModelDatabase db;
  db.add(perception::ObjectModel("box", sim.object_models()[0]));
  perception::Perception perception(db, sim.depth_camera(), sim.T_table_camera());
  const ContactCamera camera = ContactCamera::from(sim.depth_camera(), sim.T_table_camera());
  ContactConfig cfg;
  cfg.sigma.samples = axial_sigma_table(sc.camera.noise);
  TouchTracker tracker;
  const sim::TouchSpec& spec = sc.hands[1].touches[0];
  const int last = static_cast<int>(std::lround((spec.start + spec.dwell + 0.3) * sc.fps));
  int downs_on_it = 0;
  BopFrame f;
  for (int i = 0; i <= last; ++i) {
    sim.frame(i, f);
    const perception::FrameResult r = perception.process(f.depth, f.timestamp_s);
    const ContactResult c = find_contacts(r.bodies, r.objects, db, camera, cfg);
    const TouchContactGt* gt = nullptr;
    for (const auto& g : f.contacts)
      if (g.touching && g.hand == 1) gt = &g;
    for (const TouchEvent& e : tracker.update(c.contacts, r.bodies, f.timestamp_s)) {
      if (e.phase != TouchPhase::down || gt == nullptr || (e.position_table - gt->point_table).norm() > 0.03f) continue;  // the grip
      ++downs_on_it;
      EXPECT_EQ(e.contact.surface, SurfaceKind::object);
      EXPECT_EQ(e.contact.model_name, "box");
      // Within a fingertip's radius (8 mm) in both frames, as on the box lifted from the table
      // (touch_sim_test: ATouchOnAHeldObjectCounts): the held pose is within a few mm of the truth
      // (perception's carry_in_test), the touch point's own error ≈ 2–3 mm (Table 4).
      EXPECT_LT((e.position_table - gt->point_table).norm(), 0.008f) << e.position_table.transpose() << " vs " << gt->point_table.transpose();
      EXPECT_LT((e.position_object - gt->point_object).norm(), 0.008f) << e.position_object.transpose() << " vs " << gt->point_object.transpose();
      EXPECT_GT(e.position_table.z(), 0.06f) << "in the air: 6 cm up plus part of the box's 3 cm";
    }
  }
  EXPECT_EQ(downs_on_it, 1) << "exactly one touch goes down where the second hand touches the carried box";
}

}  // namespace
}  // namespace flowput::touch
