#pragma once
// Simulated touch runs for the touch tests: perception and touch detection over segments of a
// scenario, against the simulator's contact ground truth.
#include <cmath>
#include <memory>
#include <stdexcept>
#include <vector>

#include "perception/pipeline.hpp"
#include "sim/depth_noise.hpp"
#include "sim/simulator.hpp"
#include "touch/touch_contacts.hpp"
#include "touch/touch_tracker.hpp"

namespace flowput::touch {

// Runs perception on frame 0 (recognition) and then on the frames of [first, last], feeding a
// fresh touch tracker with the contacts; returns the events of those frames.
struct SegmentRun {
  std::vector<TouchEvent> events;
  std::vector<std::vector<TouchContact>> contacts;  // per frame of the segment
  std::vector<BopFrame> frames;
  std::vector<std::vector<perception::TrackedObject>> objects;  // perception's, per frame
  std::vector<std::vector<perception::Cluster>> bodies;         // perception's, per frame (keep_bodies)
};

class SimRunner {
 public:
  // The pipeline finds the table in the frames (its plane fit on frame 0, then its per-pixel
  // table model), as with a real camera: nothing of the simulator's truth is handed in.
  explicit SimRunner(const sim::Scenario& sc, perception::PipelineConfig pipeline = {}, bool keep_bodies = false)
      : SimRunner(sc, std::move(pipeline), keep_bodies, false) {}
  // The oracle variant: the simulator's true table pose handed to the pipeline (for a test that
  // isolates touch from the table fit; say why where it is used).
  static SimRunner with_true_table(const sim::Scenario& sc, perception::PipelineConfig pipeline = {}, bool keep_bodies = false) {
    return SimRunner(sc, std::move(pipeline), keep_bodies, true);
  }
  SimRunner(const SimRunner&) = delete;  // perception_ holds a reference to db_
  SimRunner& operator=(const SimRunner&) = delete;

  SegmentRun segment(int first, int last) {
    SegmentRun run;
    TouchTracker tracker;
    for (int i = first; i <= last; ++i) {
      BopFrame f = sim_.frame(i);
      const perception::FrameResult r = perception_->process(f.depth, f.timestamp_s);
      follow_table();
      const ContactResult c = find_contacts(r.bodies, r.objects, db_, camera_, cfg_);
      for (auto& e : tracker.update(c.contacts, r.bodies, f.timestamp_s)) run.events.push_back(e);
      if (keep_bodies_) run.bodies.push_back(r.bodies);
      run.contacts.push_back(c.contacts);
      run.objects.push_back(r.objects);
      if (!keep_bodies_) f.depth = {};
      f.rgb = {};
      f.ir = {};
      run.frames.push_back(std::move(f));
    }
    return run;
  }
  // The table pose the pipeline uses (its own fit, refined online; the truth with_true_table).
  const Pose& T_table_camera() const { return *perception_->T_table_camera(); }
  // The simulator's table frame in the pipeline's: ground truth (poses, contacts) taken into the
  // frame the pipeline reports in, for scoring. Identity with with_true_table().
  Pose T_table_sim() const { return T_table_camera() * sim_.T_table_camera().inverse(); }
  int frame_of(double t) const { return static_cast<int>(std::lround(t * sim_.scenario().fps)); }
  const sim::Simulator& sim() const { return sim_; }
  const perception::ModelDatabase& db() const { return db_; }
  const ContactCamera& camera() const { return camera_; }
  const ContactConfig& contact_config() const { return cfg_; }

 private:
  SimRunner(const sim::Scenario& sc, perception::PipelineConfig pipeline, bool keep_bodies, bool true_table) : sim_(sc), keep_bodies_(keep_bodies) {
    for (size_t k = 0; k < sim_.object_models().size(); ++k) db_.add(perception::ObjectModel(sc.objects[k].name, sim_.object_models()[k]));
    perception_ = true_table ? std::make_unique<perception::Perception>(db_, sim_.depth_camera(), sim_.T_table_camera(), std::move(pipeline))
                             : std::make_unique<perception::Perception>(db_, sim_.depth_camera(), std::move(pipeline));
    cfg_.sigma.samples = axial_sigma_table(sc.camera.noise);
    const BopFrame f0 = sim_.frame(0);
    const perception::FrameResult r0 = perception_->process(f0.depth, f0.timestamp_s);
    if (!perception_->T_table_camera()) throw std::runtime_error("SimRunner: no table found in frame 0 of '" + sc.name + "': " + r0.table.message);
    follow_table();
  }
  // The touch stage's camera follows the pipeline's table pose (as the server's does).
  void follow_table() {
    const Pose& T = *perception_->T_table_camera();
    if (!camera_set_ || T.matrix() != camera_T_.matrix()) camera_ = ContactCamera::from(sim_.depth_camera(), T), camera_T_ = T, camera_set_ = true;
  }

  sim::Simulator sim_;
  perception::ModelDatabase db_;
  std::unique_ptr<perception::Perception> perception_;
  ContactCamera camera_;
  ContactConfig cfg_;
  Pose camera_T_ = Pose::Identity();  // the table pose camera_ was made from
  bool camera_set_ = false;
  bool keep_bodies_ = false;
};

// The middle of a touch's dwell: the ground-truth contact there.
inline const TouchContactGt* touching(const BopFrame& f) {
  for (const auto& c : f.contacts)
    if (c.touching) return &c;
  return nullptr;
}

}  // namespace flowput::touch
