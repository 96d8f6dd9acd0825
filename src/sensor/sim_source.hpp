#pragma once
// The simulator as a live source: frame k of the scenario at k / fps, paced in real time (or as
// fast as asked, for tests), with the scenario's objects and hands drivable at run time, so an
// application can be tried without hardware (issue 6: "lets API clients drive its hands and
// objects").
//
// Past the scenario's `frames` the clock keeps running (paths wait at their last waypoint,
// overrides still apply) unless stop_at_end is set, when the source reports `ended`.
//
// Thread safety: next() and restart() from one thread; set_*/clear_overrides/status from any.
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "sensor/frame_source.hpp"
#include "sensor/pacer.hpp"
#include "sim/simulator.hpp"

namespace flowput::sensor {

struct SimSourceConfig {
  bool real_time = true;      // pace frames at the scenario's fps; false: as fast as next() is called
  bool stop_at_end = false;   // report `ended` after the scenario's frame count
  bool color = true;          // deliver the colour image
  bool ir = true;             // deliver the IR image
  // Hand the simulator's true table pose out with every frame (SensorFrame::T_table_camera): an
  // oracle, for tests that isolate a stage from the table fit. Off (the default), the source is
  // a camera that does not know its table, and the consumer finds it in the frames.
  bool true_table = false;
};

class SimSource final : public FrameSource {
 public:
  // Throws InputError for a scenario whose models cannot be loaded.
  explicit SimSource(sim::Scenario scenario, SimSourceConfig cfg = {});

  bool next(SensorFrame& out) override;
  void restart() override;
  SourceStatus status() const override;
  std::string describe() const override;
  double frame_rate_hz() const override { return sim_.scenario().fps; }

  const sim::Simulator& simulator() const { return sim_; }
  // Ground truth of the last frame delivered (poses, contacts), as the simulator made it.
  BopFrame last_frame_truth() const;

  // Index of the scenario object / hand with that name; InputError("sim", ...) naming the
  // names there are when there is none.
  size_t object_index(const std::string& name) const;
  size_t hand_index(const std::string& name) const;
  // From the next frame on: the object stands at T_table_object (table frame, metres); the hand
  // is at `pose` (nullopt: away). Overrides stay until cleared and survive restart().
  void set_object_pose(size_t object, const Pose& T_table_object);
  void set_hand_pose(size_t hand, const std::optional<sim::HandPose>& pose);
  void clear_overrides();
  sim::SceneOverrides overrides() const;
  // What the simulated projector shows from the next frame on (the closed loop, issue 7: the
  // colour camera sees it, the IR does not); empty = dark. From any thread.
  void set_projector_image(const ColorImage& image);

 private:
  sim::Simulator sim_;
  SimSourceConfig cfg_;
  Pacer pacer_;
  mutable std::mutex mutex_;  // guards overrides_, status_, truth_
  sim::SceneOverrides overrides_;
  std::optional<ColorImage> projector_pending_;  // applied by next() (Simulator::set_projector_image is not thread-safe)
  SourceStatus status_;
  BopFrame frame_;            // the simulator's output, reused
  BopFrame truth_;            // poses and contacts of the last frame (no images)
  std::int64_t index_ = 0;
};

}  // namespace flowput::sensor
