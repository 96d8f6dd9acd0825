#pragma once
// The live sources of `flowput record`, `calibrate` and `doctor`: a source spec (sensor's
// make_source) with scenario overrides and, for testing what real cameras do, injected faults
// (sensor::FaultSource): "--fault lost:40-60,drop:3,drop:7".
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "calibration/pattern_display.hpp"
#include "calibration/virtual_rig.hpp"
#include "io/bop_scene.hpp"
#include "sensor/fault_source.hpp"
#include "sensor/frame_source.hpp"

namespace flowput::cli {

struct LiveSourceOptions {
  bool real_time = true;                 // sim and replay: pace at the frame rate
  std::vector<std::string> overrides;    // sim: scenario "key=value" overrides
  std::string faults;                    // "" or a fault list, see parse_fault_plan
};

// "lost:A-B" (frames A..B lost; "lost:A" one frame), "covered:A-B" (the lens covered) and
// "drop:K", comma-separated. Throws UsageError naming the flag for anything else.
struct FaultSpec {
  sensor::FaultPlan plan;
  std::vector<std::pair<int, int>> covered;
  std::vector<std::pair<int, int>> unpaired;
};
FaultSpec parse_fault_plan(const std::string& text);
// `inner` with the faults of `text` injected.
std::unique_ptr<sensor::FrameSource> with_faults(std::unique_ptr<sensor::FrameSource> inner, const std::string& text);

std::unique_ptr<sensor::FrameSource> open_live_source(const std::string& spec, const LiveSourceOptions& options);

// What a recording of `source` says about itself (flowput_scene.json): the simulator's or the
// replayed scene's description without its objects (a recording has no ground truth), else the
// frame rate and the source's name; the camera is taken from the first frame.
BopSceneInfo recording_info(const sensor::FrameSource& source);

// A SensorFrame as frame `image_id` of a recording (world = table frame when the pose is known).
void to_bop_frame(const sensor::SensorFrame& in, int image_id, BopFrame& out);

// ---------------------------------------------------------------------------------------------
// A camera with a projector for the live commands (calibrate, doctor): a real camera with a
// window on a monitor, or the virtual hardware (calibration/virtual_rig.hpp) for sim: sources.

struct LiveHardware {
  std::unique_ptr<calibration::VirtualRig> rig;      // sim: sources
  std::unique_ptr<sensor::FrameSource> camera;       // what the commands read
  std::unique_ptr<calibration::PatternDisplay> window;  // real projectors
  calibration::PatternDisplay* display = nullptr;    // null: no projector asked for
  std::function<bool(bool)> set_auto_exposure;       // empty: the camera has no switch
  // Before view v (v = -1: the empty table): the virtual hardware moves the targets; a real set-up
  // waits for the user's Enter unless told not to.
  std::function<void(int)> arrange;
};

// `settings`: --rig key=value items (VirtualRigConfig: latency_min, latency_max, drop,
// auto_exposure, drift_px, warmup_s, seed). Throws UsageError for an unknown key or value.
calibration::VirtualRigConfig parse_rig_settings(const std::vector<std::string>& settings, bool real_time);

// `projector`: "" (none), "sim" (sim: sources only) or "window:NAME". A window that cannot be
// opened throws InputError listing the monitors there are.
LiveHardware open_live_hardware(const std::string& source, const std::string& projector, const LiveSourceOptions& options,
                                const std::vector<std::string>& rig_settings, bool wait_for_enter);

// The displays a set-up has, "name WxH" each: the virtual hardware's "sim", or the monitors.
std::vector<std::string> list_displays(const LiveHardware& hw);

}  // namespace flowput::cli
