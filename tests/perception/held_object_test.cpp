// Held objects (§9.3): a hand lifts a tracked box 7 cm, tilts it by 8°, carries it 18 cm and puts it
// down (scenarios/held_box.yaml). The paper lost an object as soon as it left the table; FlowPut
// tracks it in 6 DoF while held. Ground truth: the simulator's pose of every frame.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "perception/pipeline.hpp"
#include "perception/track_eval.hpp"
#include "sim/simulator.hpp"
#include "table_truth.hpp"

namespace flowput::perception {
namespace {

struct HeldRun {
  std::vector<ObjectTrackEval> eval;
  int frames_held = 0, frames_lifted = 0;   // reported held / true height above 1 cm
  int held_while_resting = 0;               // reported held in a frame where it truly rests (after settling)
  int last_held_frame = -1, put_down_frame = -1;
  float worst_lifted_translation = 0;       // metres, while truly lifted
  float final_height = 1;                   // reported z of the last frame
};

HeldRun run(PipelineConfig cfg) {
  const sim::Scenario sc = sim::load_scenario(sim::resolve_scenario("held_box"));
  const sim::Simulator sim(sc);
  ModelDatabase db;
  db.add(ObjectModel("box", sim.object_models()[0]));
  Perception perception(db, sim.depth_camera(), sim.T_table_camera(), cfg);
  HeldRun out;
  std::vector<GtPose> gt;
  std::vector<EstimatedPose> est;
  for (int i = 0; i < sc.frames; ++i) {
    const BopFrame f = sim.frame(i);
    const FrameResult r = perception.process(f.depth, f.timestamp_s);
    // Heights above the table under the box (table_truth.hpp): on real_desk the table sags.
    const Pose T_true = testing::truth_above_table(sim, sim.state_at(f.timestamp_s).T_table_object[0], sim.object_models()[0].bounds());
    const float height = T_true.translation().z();
    // Resting: 0 on an ideal table; on a warped one within the warp's curvature over the box (µm).
    const bool resting = std::abs(height) < 1e-4f;
    gt.push_back({i, "box", T_true, f.gt_info[0].visib_fract});
    if (height > 0.01f) ++out.frames_lifted;
    if (resting && out.put_down_frame < 0 && i > sc.fps * 2) out.put_down_frame = i;
    for (const TrackedObject& reported : r.objects) {
      TrackedObject o = reported;
      o.T_table_object = testing::estimate_above_table(reported);
      // The box looks the same after a half turn about its vertical axis, and which of its two yaws
      // recognition reports is a matter of noise: score the estimate modulo that symmetry (the one
      // of the two equivalent poses nearer to the truth).
      const Pose T_turned = o.T_table_object * Eigen::AngleAxisf(static_cast<float>(M_PI), Eigen::Vector3f::UnitZ());
      const Pose& T_est = rotation_distance(T_turned, T_true) < rotation_distance(o.T_table_object, T_true) ? T_turned : o.T_table_object;
      est.push_back({i, o.model_name, o.id, T_est, o.status != TrackStatus::lost});
      if (o.held) {
        ++out.frames_held;
        out.last_held_frame = i;
      }
      // Resting on the table (before the lift, and from 5 frames after the put-down on).
      if (o.held && resting && (i < sc.fps * 1.0 || (out.put_down_frame >= 0 && i > out.put_down_frame + 5))) ++out.held_while_resting;
      if (height > 0.01f && o.status != TrackStatus::lost) {
        // The box is symmetric under a half turn about its vertical axis: compare with the closer.
        const Pose T_flip = T_true * Eigen::AngleAxisf(static_cast<float>(M_PI), Eigen::Vector3f::UnitZ());
        const float e = std::min(translation_distance(o.T_table_object, T_true), translation_distance(o.T_table_object, T_flip));
        out.worst_lifted_translation = std::max(out.worst_lifted_translation, e);
      }
      out.final_height = o.T_table_object.translation().z();
    }
  }
  out.eval = evaluate_tracking(gt, est);
  return out;
}

TEST(HeldObject, IsTrackedIn6DofWhileLiftedCarriedAndPutDown) {
  const HeldRun r = run({});
  ASSERT_EQ(r.eval.size(), 1u);
  const ObjectTrackEval& e = r.eval[0];
  const std::string what = std::to_string(e.frames_within) + " of " + std::to_string(e.frames_counted) + " within, lost " +
                           std::to_string(e.frames_lost) + ", max " + std::to_string(e.translation_max * 1e3) + " mm, " +
                           std::to_string(e.rotation_max * 57.3) + " deg; in the air max " +
                           std::to_string(r.worst_lifted_translation * 1e3) + " mm; held " + std::to_string(r.frames_held) + " of " +
                           std::to_string(r.frames_lifted) + " lifted frames, last held " + std::to_string(r.last_held_frame) +
                           ", put down " + std::to_string(r.put_down_frame);
  std::printf("held box: %s\n", what.c_str());
  // Never lost, from recognition in the first frame to the end, lifted or not.
  EXPECT_EQ(e.recognised_frame, 0) << what;
  EXPECT_EQ(e.frames_lost, 0) << what;
  // The paper's criterion (§8.2: 3 mm on every axis and 5°) on at least 90 % of the frames; the
  // frames of the lift's start may miss it while the pose switches from 3 to 6 DoF (the first
  // 6 mm of the lift are needed to tell a lifted box from noise: PipelineConfig::held_lift).
  EXPECT_GE(e.frames_within, e.frames_counted * 9 / 10) << what;
  // While in the air: §8.2's 3 mm plus 1.5 mm everywhere (measured 3.5 mm worst): the hand
  // holding it covers part of its top and a second hand touches it, so a little pull remains
  // on the few frames where the visible points constrain it least.
  EXPECT_LT(r.worst_lifted_translation, 0.0045f) << what;
  // Reported as held while in the air, and not while it rests.
  EXPECT_GE(r.frames_held, r.frames_lifted * 8 / 10) << "held " << r.frames_held << " of " << r.frames_lifted << " lifted frames";
  EXPECT_EQ(r.held_while_resting, 0);
  ASSERT_GE(r.put_down_frame, 0);
  EXPECT_LE(r.last_held_frame, r.put_down_frame + 5) << "put down at frame " << r.put_down_frame;
  // Back on the table: snapped onto it (z = 0 exactly: 3-DoF tracking again).
  EXPECT_EQ(r.final_height, 0.0f);
}

TEST(HeldObject, WithoutTheHeldModeTheLiftedBoxIsLost) {
  // The paper's behaviour (§9.3), as a check that the scenario really needs the held mode: with it
  // switched off the table-bound tracker cannot follow the lift.
  PipelineConfig cfg;
  cfg.held_lift = 1e9f;
  cfg.held_tilt_deg = 1e9f;
  cfg.body_split.enabled = false;  // it would find the lifted box in the hand's body and hand it to the held mode
  const HeldRun r = run(cfg);
  ASSERT_EQ(r.eval.size(), 1u);
  std::printf("held mode off: %d of %d frames within, %d lost\n", r.eval[0].frames_within, r.eval[0].frames_counted, r.eval[0].frames_lost);
  EXPECT_GT(r.eval[0].frames_lost + (r.eval[0].frames_counted - r.eval[0].frames_within), 10);
  EXPECT_EQ(r.frames_held, 0);
}

}  // namespace
}  // namespace flowput::perception
