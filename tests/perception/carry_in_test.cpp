// Objects that arrive in a hand (§9.3, body_split.hpp): scenarios/carry_in.yaml carries a box in
// from beyond the camera's view 6 cm above the table (tilted 6°), sets it down and lets go; it
// is never seen resting before. Ground truth: the simulator's pose of every frame.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>

#include "core/depth_cloud.hpp"
#include "perception/body_split.hpp"
#include "perception/pipeline.hpp"
#include "sim/shapes.hpp"
#include "sim/simulator.hpp"
#include "table_truth.hpp"

namespace flowput::perception {
namespace {

// Whether the whole model box at T_table_object projects into the image (3 pixels inside).
bool fully_in_view(const sim::Simulator& sim, const Aabb& box, const Pose& T_table_object) {
  const Pose T_camera_object = sim.T_table_camera().inverse() * T_table_object;
  const CameraModel& cam = sim.depth_camera();
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3f c((k & 1) ? box.max.x() : box.min.x(), (k & 2) ? box.max.y() : box.min.y(), (k & 4) ? box.max.z() : box.min.z());
    const auto px = cam.project((T_camera_object * c).cast<double>());
    if (!px || px->x() < 3 || px->y() < 3 || px->x() > cam.width - 4 || px->y() > cam.height - 4) return false;
  }
  return true;
}

struct CarryRun {
  int in_view_frame = -1;       // first frame the box is wholly in the image
  int recognised_frame = -1;    // first frame perception reports it
  bool recognised_held = false; // reported held when recognised
  float recognised_height = 0;  // its true height then (metres)
  std::set<int> ids;            // every object id reported
  int frames_lost = 0;          // after recognition
  int frames_held = 0, frames_lifted_after = 0;  // reported held; truly in the air (> 1 cm) after recognition
  float worst_held_translation = 0;   // metres, while truly in the air after recognition (3 frames settling)
  float worst_held_rotation = 0;      // radians, the same
  float final_translation = 1, final_height = 1;
  int release_frame = -1;       // first frame after the carrying hand let go
};

// The error of a pose; a box is symmetric under a half turn about its vertical axis: the error
// to the closer pose.
std::pair<float, float> pose_error(const Pose& est, const Pose& truth, bool half_turn_symmetric) {
  if (!half_turn_symmetric) return {translation_distance(est, truth), rotation_distance(est, truth)};
  const Pose flip = truth * Eigen::AngleAxisf(static_cast<float>(M_PI), Eigen::Vector3f::UnitZ());
  const float t = std::min(translation_distance(est, truth), translation_distance(est, flip));
  const float r = std::min(rotation_distance(est, truth), rotation_distance(est, flip));
  return {t, r};
}

// The body search is on by default (BodySplitConfig::enabled): these tests run the defaults.
PipelineConfig with_search() {
  PipelineConfig cfg;
  EXPECT_TRUE(cfg.body_split.enabled) << "the body search is on by default";
  return cfg;
}

CarryRun run(PipelineConfig cfg, const std::vector<std::string>& overrides = {}, bool half_turn_symmetric = true) {
  const sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("carry_in"), overrides);
  const sim::Simulator sim(sc);
  ModelDatabase db;
  db.add(ObjectModel("box", sim.object_models()[0]));
  Perception perception(db, sim.depth_camera(), sim.T_table_camera(), cfg);
  CarryRun out;
  BopFrame f;
  for (int i = 0; i < sc.frames; ++i) {
    sim.frame(i, f);
    const FrameResult r = perception.process(f.depth, f.timestamp_s);
    // z above the table under the box on both sides (table_truth.hpp: on real_desk the table sags).
    const Pose T_true = testing::truth_above_table(sim, sim.state_at(f.timestamp_s).T_table_object[0], db.model(0).bounds());
    if (out.in_view_frame < 0 && fully_in_view(sim, db.model(0).bounds(), T_true)) out.in_view_frame = i;
    if (out.release_frame < 0 && i > 0 && !sim.state_at(f.timestamp_s).hands[0]) out.release_frame = i;
    const bool lifted = T_true.translation().z() > 0.01f;
    if (out.recognised_frame >= 0 && lifted) ++out.frames_lifted_after;
    for (const TrackedObject& o : r.objects) {
      out.ids.insert(o.id);
      if (out.recognised_frame < 0) {
        out.recognised_frame = i;
        out.recognised_held = o.held;
        out.recognised_height = T_true.translation().z();
      }
      if (o.status == TrackStatus::lost) ++out.frames_lost;
      if (o.held) ++out.frames_held;
      const Pose T_est = testing::estimate_above_table(o);
      const auto [et, er] = pose_error(T_est, T_true, half_turn_symmetric);
      // Confident frames only: a rejected frame reports the prediction it coasts on.
      if (lifted && i >= out.recognised_frame + 3 && o.status != TrackStatus::lost && o.confidence >= cfg.tracker.min_confidence) {
        out.worst_held_translation = std::max(out.worst_held_translation, et);
        out.worst_held_rotation = std::max(out.worst_held_rotation, er);
      }
      out.final_translation = et;
      out.final_height = T_est.translation().z();  // above the table model under it: 0 once snapped onto it
    }
  }
  return out;
}

std::string describe(const CarryRun& r) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "in view at frame %d, recognised at %d (held %d, %.1f cm up), ids %zu, lost %d, held %d of %d lifted frames, "
                "worst in the air %.1f mm / %.1f deg, final %.1f mm at z %.4f, released at frame %d",
                r.in_view_frame, r.recognised_frame, r.recognised_held, r.recognised_height * 100, r.ids.size(), r.frames_lost, r.frames_held,
                r.frames_lifted_after, r.worst_held_translation * 1e3, r.worst_held_rotation * 57.3, r.final_translation * 1e3,
                r.final_height, r.release_frame);
  return buf;
}

TEST(CarryIn, ABoxCarriedInIsRecognisedWhileHeldAndKeepsItsIdThroughThePutDown) {
  const CarryRun r = run(with_search());
  const std::string what = describe(r);
  std::printf("carry_in: %s\n", what.c_str());
  ASSERT_GE(r.in_view_frame, 0) << what;
  ASSERT_GE(r.recognised_frame, 0) << what;
  // Recognised in the air, in the hand: searches run every 3rd frame and a find needs a second
  // one to confirm it (PipelineConfig::held_confirmations), so 2 × 3 frames after it is wholly in
  // view, plus 3 for the first search that sees enough of it (it may also come before).
  EXPECT_LE(r.recognised_frame, r.in_view_frame + 9) << what;
  EXPECT_TRUE(r.recognised_held) << what;
  EXPECT_GT(r.recognised_height, 0.05f) << what;
  // One object, one id, never lost: tracked held from the hand to the table.
  EXPECT_EQ(r.ids.size(), 1u) << what;
  EXPECT_EQ(r.frames_lost, 0) << what;
  // Held while in the air (a frame or two of the put-down may already be tracked upright).
  EXPECT_GE(r.frames_held, r.frames_lifted_after * 9 / 10) << what;
  // Pose in the air within 5 mm and the paper's 5° (§8.2) on every frame from the third after
  // recognition: the held mode's accuracy (held_object_test: 3.3 mm with a hand over the top and
  // another on a side; the hand covers a fifth of the box's top and the other hand a side).
  EXPECT_LT(r.worst_held_translation, 0.005f) << what;
  EXPECT_LT(r.worst_held_rotation, 5.0f * static_cast<float>(M_PI) / 180) << what;
  // Down and released: on the table (3-DoF tracking again: z = 0 exactly), within the paper's
  // 3 mm (§8.2).
  EXPECT_EQ(r.final_height, 0.0f) << what;
  EXPECT_LT(r.final_translation, 0.003f) << what;
}

TEST(CarryIn, TheToyCarCarriedInFromTheSouthToo) {
  // Another model (not symmetric, no flat top) and another arm: from the user's edge, at 5 cm.
  const CarryRun r = run(with_search(), {"objects[0].model=toy_car", "hands[0].side=south",
                              "objects[0].path.waypoints=[[0.05, -0.65, 0.05, 0], [0.05, 0.0, 0.05, 0], [0.05, 0.0, 0.0, 0]]"},
                       false);
  const std::string what = describe(r);
  std::printf("toy car: %s\n", what.c_str());
  ASSERT_GE(r.in_view_frame, 0) << what;
  ASSERT_GE(r.recognised_frame, 0) << what;
  EXPECT_LE(r.recognised_frame, r.in_view_frame + 9) << what;
  EXPECT_TRUE(r.recognised_held) << what;
  // The identity survives the put-down. The held mode's 6-DoF tracker loses the car for a few
  // frames where its path turns from along to down at 25 cm/s while the second hand touches it
  // (the constant-velocity prediction 12 mm off); the body search finds it again with its id
  // (Perception's lost-track re-acquisition). Not this module's; see PERCEPTION.md.
  EXPECT_EQ(r.ids.size(), 1u) << what;
  EXPECT_LE(r.frames_lost, 1) << what;
  EXPECT_LT(r.worst_held_translation, 0.005f) << what;
  EXPECT_EQ(r.final_height, 0.0f) << what;
  EXPECT_LT(r.final_translation, 0.003f) << what;
}

TEST(CarryIn, WithoutTheBodySearchTheBoxIsFoundOnlyAfterTheHandLetsGo) {
  // The limitation the search removes (§9.3): the box is part of the arm's body cluster until the
  // hand lets go, so the scenario really needs it.
  PipelineConfig cfg;
  cfg.body_split.enabled = false;
  const CarryRun r = run(cfg);
  std::printf("body search off: %s\n", describe(r).c_str());
  ASSERT_GE(r.release_frame, 0);
  EXPECT_GE(r.recognised_frame, r.release_frame) << describe(r);
}

TEST(CarryIn, BareHandsAndArmsGiveNoObjects) {
  // A hand touching the table in several places and swiping, with every shipped tangible in the
  // database and nothing on the table: the body search runs on every third frame and must find
  // nothing in a hand or an arm.
  const std::string yaml = R"(
frames: 96
hands:
  - name: right
    side: south
    offset: 0.06
    touches:
      - {target: table, top: [0.0, -0.05], start: 0.2, dwell: 0.3}
      - {target: table, top: [0.15, 0.1], start: 1.4, dwell: 0.3}
      - {target: table, top: [-0.2, 0.05], start: 2.6, dwell: 0.3, gap: 0.02}
  - name: left
    side: west
    touches:
      - {target: table, top: [-0.1, -0.1], start: 0.5, dwell: 1.5}
)";
  const sim::Scenario sc = sim::parse_scenario(yaml, "hands_only.yaml");
  const sim::Simulator sim(sc);
  ModelDatabase db;
  for (const char* name : {"box_10x6x3", "box_5x5x2", "toy_car", "relief_map", "blob_medium"})
    db.add(ObjectModel(name, sim::make_shape(name)));
  Perception perception(db, sim.depth_camera(), sim.T_table_camera(), with_search());
  int objects = 0, bodies = 0;
  BopFrame f;
  for (int i = 0; i < sc.frames; ++i) {
    sim.frame(i, f);
    const FrameResult r = perception.process(f.depth, f.timestamp_s);
    for (const auto& o : r.objects) ADD_FAILURE() << "frame " << i << ": " << o.model_name << " at " << o.T_table_object.translation().transpose();
    objects += static_cast<int>(r.objects.size());
    bodies += static_cast<int>(r.bodies.size());
  }
  EXPECT_EQ(objects, 0);
  EXPECT_GT(bodies, sc.frames) << "both arms in view most of the time: the search had bodies to look at";
}

TEST(CarryIn, TouchTargetsGiveNoNewObjects) {
  // touch_targets: a hand touches a block and a relief map resting on the table (recognised in
  // frame 0) and moves between them; its body, while touching, holds a tracked object and is not
  // searched, and in between it is a bare hand: no third object.
  const sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("touch_targets"));
  const sim::Simulator sim(sc);
  ModelDatabase db;
  for (size_t k = 0; k < sim.object_models().size(); ++k) db.add(ObjectModel(sc.objects[k].name, sim.object_models()[k]));
  Perception perception(db, sim.depth_camera(), sim.T_table_camera(), with_search());
  std::set<int> ids;
  BopFrame f;
  for (int i = 0; i < sc.frames; i += 1) {
    sim.frame(i, f);
    for (const auto& o : perception.process(f.depth, f.timestamp_s).objects) ids.insert(o.id);
  }
  EXPECT_EQ(ids.size(), 2u);
}

TEST(BodySplit, BareHandsAreRejectedBeforeAnyFitAndACarriedBoxIsNot) {
  // The cheap test before ICP (BodySplitConfig::min_front_width), which lets the search be on by
  // default: cluttered_table's two pointing hands (three models in the database) align no seed at
  // all, while the box carried in is still found, from the seeds that pass.
  int width = 0, height = 0;
  auto bodies_of = [&width, &height](const char* scenario, int frame, ModelDatabase& db, TrackerConfig& tracker) {
    const sim::Scenario sc = sim::load_scenario(sim::resolve_scenario(scenario));
    const sim::Simulator sim(sc);
    for (size_t k = 0; k < sim.object_models().size(); ++k) db.add(ObjectModel(sc.objects[k].name, sim.object_models()[k]));
    tracker.camera_position_table = sim.T_table_camera().translation();
    const BopFrame f = sim.frame(frame);
    width = f.depth.width, height = f.depth.height;
    std::vector<Cluster> bodies;
    for (Cluster& c : preprocess(f.depth, pixel_rays(sim.depth_camera()), sim.T_table_camera()).clusters)
      if (c.touches_border && c.points_table.size() >= 500) bodies.push_back(std::move(c));
    return bodies;
  };
  const BodySplitConfig cfg;
  int searched = 0;
  for (int frame : {2, 6, 11}) {
    ModelDatabase db;
    TrackerConfig tracker;
    for (const Cluster& b : bodies_of("cluttered_table", frame, db, tracker)) {
      const BodySplitResult r = find_object_in_body(b, width, height, PreprocessConfig{}.border_margin_px, db, tracker, cfg);
      ++searched;
      EXPECT_FALSE(r.found) << "frame " << frame;
      EXPECT_EQ(r.hypotheses, 0) << "frame " << frame << ": " << r.reason;
      EXPECT_GT(r.narrow, 0) << "frame " << frame;
    }
  }
  EXPECT_GE(searched, 5) << "both arms in view";
  ModelDatabase db;
  TrackerConfig tracker;
  const std::vector<Cluster> carried = bodies_of("carry_in", 30, db, tracker);
  ASSERT_EQ(carried.size(), 1u);
  const BodySplitResult r = find_object_in_body(carried[0], width, height, PreprocessConfig{}.border_margin_px, db, tracker, cfg);
  EXPECT_TRUE(r.found) << r.reason;
  EXPECT_GE(r.hypotheses, 1);
}

TEST(BodySplit, EmptyOrSmallBodiesGiveAReasonNotAnObject) {
  const sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("carry_in"));
  const sim::Simulator sim(sc);
  ModelDatabase db;
  db.add(ObjectModel("box", sim.object_models()[0]));
  const Cluster empty;
  BodySplitResult r = find_object_in_body(empty, 512, 424, 3, db, {});
  EXPECT_FALSE(r.found);
  EXPECT_NE(r.reason.find("too small"), std::string::npos) << r.reason;
  // Enough points but none on the image border: no entry, nothing to search from.
  Cluster floating;
  for (int k = 0; k < 600; ++k) {
    floating.pixels.push_back((100 + k / 30) * 512 + 200 + k % 30);
    floating.points_table.emplace_back(0.003f * static_cast<float>(k % 30), 0.003f * static_cast<float>(k / 30), 0.05f);
  }
  r = find_object_in_body(floating, 512, 424, 3, db, {});
  EXPECT_FALSE(r.found);
  EXPECT_FALSE(r.reason.empty());
  // An empty database: nothing to find, said so.
  for (int& p : floating.pixels) p -= 200;  // now on the left border
  const ModelDatabase none;
  r = find_object_in_body(floating, 512, 424, 3, none, {});
  EXPECT_FALSE(r.found);
  EXPECT_NE(r.reason.find("no model"), std::string::npos) << r.reason;
}

}  // namespace
}  // namespace flowput::perception
