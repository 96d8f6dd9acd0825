#pragma once
// Virtual hardware: the simulator as a depth camera and a projector that behave like real ones,
// for running the live calibration (live_calibration.hpp) and `flowput doctor` in tests. What a
// real set-up does, each on by default and each switchable:
//
//  - projector latency: an image given to show() is wholly on the table only from the L-th
//    camera frame after the call on, L drawn per call from [latency_min, latency_max] (jitter; the
//    order of images is kept); the frame before that one sees a blend of the old and new image
//    with probability mixed_frame_probability (the exposure straddled the switch);
//  - dropped camera frames: each camera frame is dropped with drop_probability (a
//    sensor::FaultPlan drawn from the seed; FaultSource delivers the rest with their timestamps);
//  - auto-exposure: the colour camera's gain follows the image's brightness (towards a mean grey
//    of exposure_target, by exposure_rate per frame) until set_auto_exposure(false) fixes it;
//  - projector warm-up: brightness from warmup_brightness of its warm value and an image shift
//    of up to warmup_drift_px (x), both settling with time constant warmup_tau_s from switch-on.
//
// The targets move between views (move_targets) and the table is cleared (clear_table) through
// the simulator's run-time overrides, as a user would. The truth (the simulator's projector) is
// there for the tests.
//
// Thread safety: one thread (the calibration loop's).
#include <deque>
#include <memory>
#include <random>
#include <string>

#include "calibration/pattern_display.hpp"
#include "sensor/fault_source.hpp"
#include "sensor/sim_source.hpp"

namespace flowput::calibration {

struct VirtualRigConfig {
  int latency_min_frames = 1;            // frames from show() to the first camera frame wholly showing it
  int latency_max_frames = 5;
  double mixed_frame_probability = 0.5;  // 0..1: the frame before shows a blend of old and new
  double drop_probability = 0.03;        // 0..1 of the camera frames dropped
  bool auto_exposure = true;             // the colour gain adapts until set_auto_exposure(false)
  double exposure_target = 110;          // grey levels: the mean the auto-exposure steers towards
  double exposure_rate = 0.3;            // 0..1: share of the gain correction applied per frame
  double warmup_brightness = 0.85;       // 0..1 of the warm brightness at switch-on
  double warmup_drift_px = 0.3;          // projector pixels (x) the image moves during warm-up
  double warmup_tau_s = 60;              // seconds: time constant of the warm-up
  double warmup_start_s = 0;             // seconds the projector has been on when the rig starts
  bool real_time = false;                // pace camera frames in real time (the CLI) or not (tests)
  std::uint64_t seed = 1;                // latency, blends and drops

  // A rig without the faults of real hardware: a fixed latency, no mixed or dropped frames, no
  // auto-exposure, no warm-up drift (for tests of what the loop does with clean frames).
  static VirtualRigConfig ideal(int latency_frames, std::uint64_t seed) {
    VirtualRigConfig c;
    c.latency_min_frames = c.latency_max_frames = latency_frames;
    c.mixed_frame_probability = 0;
    c.drop_probability = 0;
    c.auto_exposure = false;
    c.warmup_drift_px = 0;
    c.warmup_brightness = 1;
    c.seed = seed;
    return c;
  }
};

class VirtualRig {
 public:
  // Throws InputError (the scenario's) when its models do not load, or when its projector is
  // disabled.
  VirtualRig(sim::Scenario scenario, VirtualRigConfig cfg = {});
  ~VirtualRig();

  // The camera (a FaultSource over the virtual camera) and the display (the simulated projector,
  // "sim"); both live as long as the rig.
  sensor::FrameSource& camera();
  PatternDisplay& display();
  // The auto-exposure switch a real camera has (OpenNI2's setAutoExposureEnabled).
  void set_auto_exposure(bool enabled);
  bool auto_exposure() const;

  // Moves the scenario's objects for view `view` (0: as in the scenario; then turned about the
  // table's centre) / away from the table. From the next camera frame on.
  void move_targets(int view);
  void clear_table();

  const sim::Simulator& simulator() const;
  const CameraModel& true_projector() const;
  const Pose& true_T_table_projector() const;
  const sim::Scenario& scenario() const;

  struct State;

 private:
  std::shared_ptr<State> state_;
  std::unique_ptr<sensor::FrameSource> camera_;
  std::unique_ptr<PatternDisplay> display_;
};

}  // namespace flowput::calibration
