#include "cli/live_source.hpp"

#include <cstdio>
#include <iostream>

#include "calibration/window_display.hpp"
#include "core/error.hpp"

#include "cli/commands.hpp"
#include "sensor/make_source.hpp"
#ifdef FLOWPUT_HAVE_OPENNI2
#include "sensor/openni2_source.hpp"
#endif
#include "sensor/replay_source.hpp"
#include "sensor/sim_source.hpp"

namespace flowput::cli {

FaultSpec parse_fault_plan(const std::string& text) {
  FaultSpec spec;
  sensor::FaultPlan& plan = spec.plan;
  size_t start = 0;
  while (start <= text.size() && !text.empty()) {
    const size_t comma = text.find(',', start);
    const std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const auto colon = item.find(':');
    const std::string kind = item.substr(0, colon);
    const std::string arg = colon == std::string::npos ? "" : item.substr(colon + 1);
    // A-B or A (one frame) of --fault KIND:
    auto range = [&] {
      const auto dash = arg.find('-');
      const std::string what = "--fault " + kind + ":";
      const int first = parse_int(arg.substr(0, dash), what, 0, 100000000);
      const int last = dash == std::string::npos ? first : parse_int(arg.substr(dash + 1), what, first, 100000000);
      return std::pair{first, last};
    };
    if (kind == "lost" && !arg.empty()) {
      plan.lost_frames.push_back(range());
    } else if (kind == "covered" && !arg.empty()) {
      spec.covered.push_back(range());
    } else if (kind == "unpaired" && !arg.empty()) {
      spec.unpaired.push_back(range());
    } else if (kind == "drop" && !arg.empty()) {
      plan.dropped_frames.push_back(parse_int(arg, "--fault drop:", 0, 100000000));
    } else {
      throw UsageError("--fault expects lost:A-B, covered:A-B, unpaired:A-B or drop:K items, comma-separated, got '" + item + "'");
    }
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return spec;
}

std::unique_ptr<sensor::FrameSource> with_faults(std::unique_ptr<sensor::FrameSource> inner, const std::string& text) {
  FaultSpec f = parse_fault_plan(text);
  return std::make_unique<sensor::FaultSource>(std::move(inner), std::move(f.plan), std::move(f.covered), std::move(f.unpaired));
}

namespace {

// What an OpenNI2 device does not deliver of what the source asked for, and why, on stderr.
void print_stream_notes([[maybe_unused]] const sensor::FrameSource& source) {
#ifdef FLOWPUT_HAVE_OPENNI2
  if (const auto* oni = dynamic_cast<const sensor::OpenNI2Source*>(&source)) {
    if (const std::string note = oni->colour_note(); !note.empty())
      std::fprintf(stderr, "%s: no colour: %s\n", oni->describe().c_str(), note.c_str());
    if (const std::string note = oni->ir_note(); !note.empty())
      std::fprintf(stderr, "%s: no IR: %s\n", oni->describe().c_str(), note.c_str());
  }
#endif
}

}  // namespace

std::unique_ptr<sensor::FrameSource> open_live_source(const std::string& spec, const LiveSourceOptions& options) {
  sensor::SourceOptions so;
  so.real_time = options.real_time;
  so.sim_overrides = options.overrides;
  auto src = sensor::make_source(spec, so);
  print_stream_notes(*src);
  if (options.faults.empty()) return src;
  return with_faults(std::move(src), options.faults);
}

BopSceneInfo recording_info(const sensor::FrameSource& source) {
  const sensor::FrameSource* s = &source;
  if (const auto* f = dynamic_cast<const sensor::FaultSource*>(s)) s = &f->inner();
  BopSceneInfo info;
  if (const auto* sim = dynamic_cast<const sensor::SimSource*>(s)) info = sim->simulator().scene_info();
  else if (const auto* rep = dynamic_cast<const sensor::ReplaySource*>(s)) info = rep->scene().info();
  info.objects.clear();
  info.scenario = source.describe();
  info.frame_rate_hz = source.frame_rate_hz() > 0 ? source.frame_rate_hz() : 30;
  info.depth_camera = {};  // from the first frame
  return info;
}

void to_bop_frame(const sensor::SensorFrame& in, int image_id, BopFrame& out) {
  out.image_id = image_id;
  out.timestamp_s = in.timestamp_s;
  out.camera = in.camera;
  out.T_camera_world = in.T_table_camera ? in.T_table_camera->inverse() : Pose::Identity();
  out.depth = in.depth;
  out.rgb = in.color;
  out.ir = in.ir;
}

namespace {

double rig_number(const std::string& item, const std::string& value) {
  return parse_floats(value, "--rig " + item, 1)[0];
}

}  // namespace

calibration::VirtualRigConfig parse_rig_settings(const std::vector<std::string>& settings, bool real_time) {
  calibration::VirtualRigConfig c;
  c.real_time = real_time;
  for (const auto& item : settings) {
    const auto eq = item.find('=');
    if (eq == std::string::npos) throw UsageError("--rig expects key=value, got '" + item + "'");
    const std::string k = item.substr(0, eq), v = item.substr(eq + 1);
    if (k == "latency_min") c.latency_min_frames = parse_int(v, "--rig latency_min", 1, 30);
    else if (k == "latency_max") c.latency_max_frames = parse_int(v, "--rig latency_max", 1, 30);
    else if (k == "drop") c.drop_probability = rig_number(item, v);
    else if (k == "auto_exposure") c.auto_exposure = parse_int(v, "--rig auto_exposure", 0, 1) != 0;
    else if (k == "drift_px") c.warmup_drift_px = rig_number(item, v);
    else if (k == "warmup_s") c.warmup_start_s = rig_number(item, v);
    else if (k == "mixed") c.mixed_frame_probability = rig_number(item, v);
    else if (k == "seed") c.seed = static_cast<std::uint64_t>(parse_int(v, "--rig seed", 0, 2147483647));
    else throw UsageError("--rig: unknown key '" + k + "' (latency_min, latency_max, drop, auto_exposure, drift_px, warmup_s, mixed, seed)");
  }
  if (c.latency_max_frames < c.latency_min_frames) throw UsageError("--rig: latency_max must be >= latency_min");
  return c;
}

LiveHardware open_live_hardware(const std::string& source, const std::string& projector, const LiveSourceOptions& options,
                                const std::vector<std::string>& rig_settings, bool wait_for_enter) {
  LiveHardware hw;
  const bool sim = source.rfind("sim:", 0) == 0;
  if (projector == "sim" && !sim) throw UsageError("--projector sim needs a sim:SCENARIO source (the virtual hardware)");
  if (sim && !projector.empty() && projector != "sim")
    throw UsageError("a sim: source lights the simulated table: use --projector sim (not " + projector + ")");
  if (!projector.empty() && projector != "sim" && projector.rfind("window:", 0) != 0)
    throw UsageError("--projector expects window:NAME or sim, got '" + projector + "'");
  if (sim) {
    const std::string name = source.substr(4);
    if (name.empty()) throw UsageError("sim: needs a scenario name, e.g. sim:calib_boxes");
    hw.rig = std::make_unique<calibration::VirtualRig>(sim::load_scenario(sim::resolve_scenario(name), options.overrides),
                                                       parse_rig_settings(rig_settings, options.real_time));
    auto borrowed = std::make_unique<sensor::BorrowedSource>(hw.rig->camera());
    if (options.faults.empty()) hw.camera = std::move(borrowed);
    else hw.camera = with_faults(std::move(borrowed), options.faults);
    if (!projector.empty()) hw.display = &hw.rig->display();
    calibration::VirtualRig* rig = hw.rig.get();
    hw.set_auto_exposure = [rig](bool on) {
      rig->set_auto_exposure(on);
      return true;
    };
    hw.arrange = [rig](int view) {
      if (view < 0) rig->clear_table();
      else rig->move_targets(view);
    };
    return hw;
  }
  if (!rig_settings.empty()) throw UsageError("--rig is for the virtual hardware (sim: sources) only");
  hw.camera = open_live_source(source, options);
#ifdef FLOWPUT_HAVE_OPENNI2
  if (auto* oni = dynamic_cast<sensor::OpenNI2Source*>(hw.camera.get()))
    hw.set_auto_exposure = [oni](bool on) { return oni->set_auto_exposure(on); };
#endif
  if (projector.rfind("window:", 0) == 0) {
    hw.window = std::make_unique<calibration::WindowDisplay>(projector.substr(7));
    hw.display = hw.window.get();
  }
  hw.arrange = [wait_for_enter](int) {
    if (!wait_for_enter) return;
    std::fprintf(stderr, "  [press Enter]\n");
    std::string line;
    std::getline(std::cin, line);
  };
  return hw;
}

std::vector<std::string> list_displays(const LiveHardware& hw) {
  if (hw.rig) {
    const CameraModel& p = hw.rig->true_projector();
    return {"sim " + std::to_string(p.width) + "x" + std::to_string(p.height)};
  }
  if (hw.display) return {hw.display->describe()};
  return {};
}

}  // namespace flowput::cli
