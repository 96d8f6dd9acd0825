// A touch on an object that arrived in a hand (§9.3, scenarios/carry_in.yaml): the box is carried
// in from beyond the view, found inside the arm's body cluster (perception/body_split.hpp, on by
// default) and tracked held; the other hand touches its north side in the air while the box moves
// at 25 cm/s. The touch must land on the box's track, in its own frame, as on a resting object.
//
// Why an earlier version of this test found "0 of 1": it paired each down with the simulator's
// contact *of the same frame* and skipped downs without one. The down comes two frames before the
// simulator's contact (frame 64; the fingertip 5.7 mm from the side and closing: below the touch
// threshold on a fingertip at ≈ 1 m, the known hover-at-5-mm limit of docs/TOUCH.md), so the
// only down on the box was skipped. And with the body search off (its default then) the box was
// no object at all. Here a down is paired with the second hand's ground-truth record of its frame
// (touching or about to) and with the first frame in contact.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "perception/pipeline.hpp"
#include "sim/depth_noise.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"
#include "touch/touch_contacts.hpp"
#include "touch/touch_tracker.hpp"

namespace flowput::touch {
namespace {

TEST(CarryInTouch, ATouchOnABoxThatArrivedInAHandCounts) {
  const sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("carry_in"));
  const sim::Simulator sim(sc);
  perception::ModelDatabase db;
  db.add(perception::ObjectModel("box", sim.object_models()[0]));
  const perception::PipelineConfig pipeline;  // the defaults: the body search is on
  ASSERT_TRUE(pipeline.body_split.enabled);
  perception::Perception perception(db, sim.depth_camera(), sim.T_table_camera(), pipeline);
  const ContactCamera camera = ContactCamera::from(sim.depth_camera(), sim.T_table_camera());
  ContactConfig cfg;
  cfg.sigma.samples = axial_sigma_table(sc.camera.noise);
  TouchTracker tracker;
  const sim::TouchSpec& spec = sc.hands[1].touches[0];
  const int last = static_cast<int>(std::lround((spec.start + spec.dwell + 0.3) * sc.fps));
  const int contact_frame = static_cast<int>(std::ceil(spec.start * sc.fps - 1e-6));

  struct Down {
    int frame;
    TouchEvent event;
    TouchContactGt gt;  // the second hand's record in the frame of the down
  };
  std::vector<Down> downs;
  std::vector<std::vector<TouchContactGt>> truth;  // per frame: the second hand's records
  int box_id = -1;
  BopFrame f;
  for (int i = 0; i <= last; ++i) {
    sim.frame(i, f);
    const perception::FrameResult r = perception.process(f.depth, f.timestamp_s);
    for (const auto& o : r.objects)
      if (box_id < 0 && o.status != perception::TrackStatus::lost) box_id = o.id;
    std::vector<TouchContactGt> second;
    for (const auto& g : f.contacts)
      if (g.hand == 1) second.push_back(g);
    truth.push_back(second);
    const ContactResult c = find_contacts(r.bodies, r.objects, db, camera, cfg);
    for (const TouchEvent& e : tracker.update(c.contacts, r.bodies, f.timestamp_s)) {
      if (e.phase != TouchPhase::down || second.empty()) continue;
      // The carrying hand's grip on the box's top is 3 cm and more from the second hand's finger.
      if ((e.position_table - second[0].point_table).norm() > 0.03f) continue;
      downs.push_back({i, e, second[0]});
    }
  }
  ASSERT_GE(box_id, 0) << "the carried box was never tracked";
  ASSERT_EQ(downs.size(), 1u) << "exactly one touch goes down where the second hand touches the carried box";
  const Down& d = downs[0];
  // The first frame the simulator has the second hand in contact, at or after the down.
  const TouchContactGt* touching = nullptr;
  int touching_frame = -1;
  for (int i = d.frame; i <= last && touching == nullptr; ++i)
    for (const auto& g : truth[static_cast<size_t>(i)])
      if (g.touching) touching = &g, touching_frame = i;
  ASSERT_NE(touching, nullptr);
  std::printf("down at frame %d (contact from frame %d, scenario %d): %.1f mm off the side then; table error %.1f mm, object error %.1f mm\n",
              d.frame, touching_frame, contact_frame, d.gt.distance * 1e3, (d.event.position_table - d.gt.point_table).norm() * 1e3,
              (d.event.position_object - touching->point_object).norm() * 1e3);
  EXPECT_EQ(d.event.contact.surface, SurfaceKind::object);
  EXPECT_EQ(d.event.contact.object_id, box_id) << "the touch's target is the carried box's track";
  EXPECT_EQ(d.event.contact.model_name, "box");
  // No more than two frames early, with the fingertip within its own radius (8 mm) of the side —
  // the hover limit: a fingertip 5 mm off is within the start threshold (TOUCH.md "Hover") — and
  // no later than the two pressed frames the tracker needs.
  EXPECT_LE(d.gt.distance, 0.008f);
  EXPECT_GE(d.frame, touching_frame - 2);
  EXPECT_LE(d.frame, touching_frame + 2);
  // Within a fingertip's radius (8 mm) of the simulator's contact in the object frame (the touch
  // point does not move on the box; its own error is 2–3 mm, Table 4, and the held pose's a few
  // mm: carry_in_test), and in the table frame against the second hand's record of the same
  // frame (the box moves 8 mm a frame: a record of another frame would be that much off).
  EXPECT_LT((d.event.position_object - touching->point_object).norm(), 0.008f)
      << d.event.position_object.transpose() << " vs " << touching->point_object.transpose();
  EXPECT_LT((d.event.position_table - d.gt.point_table).norm(), 0.008f) << d.event.position_table.transpose() << " vs " << d.gt.point_table.transpose();
  EXPECT_GT(d.event.position_table.z(), 0.06f) << "in the air: 6 cm up plus part of the box's 3 cm";
}

TEST(CarryInTouch, WithoutTheBodySearchTheSecondHandTouchesNoObject) {
  // The limitation the search removes (§9.3): the carried box is part of the arm's body until
  // it is put down, so no touch before then has an object as its target.
  const sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("carry_in"));
  const sim::Simulator sim(sc);
  perception::ModelDatabase db;
  db.add(perception::ObjectModel("box", sim.object_models()[0]));
  perception::PipelineConfig pipeline;
  pipeline.body_split.enabled = false;
  perception::Perception perception(db, sim.depth_camera(), sim.T_table_camera(), pipeline);
  const ContactCamera camera = ContactCamera::from(sim.depth_camera(), sim.T_table_camera());
  ContactConfig cfg;
  cfg.sigma.samples = axial_sigma_table(sc.camera.noise);
  TouchTracker tracker;
  const sim::TouchSpec& spec = sc.hands[1].touches[0];
  const int last = static_cast<int>(std::lround((spec.start + spec.dwell) * sc.fps));
  int on_objects = 0, objects = 0;
  BopFrame f;
  for (int i = 0; i <= last; ++i) {
    sim.frame(i, f);
    const perception::FrameResult r = perception.process(f.depth, f.timestamp_s);
    objects += static_cast<int>(r.objects.size());
    for (const TouchEvent& e : tracker.update(find_contacts(r.bodies, r.objects, db, camera, cfg).contacts, r.bodies, f.timestamp_s))
      on_objects += e.contact.surface == SurfaceKind::object;
  }
  EXPECT_EQ(objects, 0);
  EXPECT_EQ(on_objects, 0);
}

}  // namespace
}  // namespace flowput::touch
