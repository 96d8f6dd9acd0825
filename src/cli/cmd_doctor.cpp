// flowput doctor: checks a set-up (camera, depth, table, lighting, projector display, calibration,
// CPU) and says what to fix, one line per check with a remedy. Exit status 0 all pass, 1 warnings,
// 2 failures. Runs on the virtual hardware (sim: sources) the same way, with faults injected
// through --set (the scenario), --fault (the camera) and --rig (the projector and camera timing).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <thread>

#include "calibration/calibration_file.hpp"
#include "calibration/check.hpp"
#include "calibration/live_calibration.hpp"
#include "calibration/window_display.hpp"
#include "cli/commands.hpp"
#include "cli/live_source.hpp"
#include "core/depth_cloud.hpp"
#include "core/error.hpp"
#include "perception/preprocess.hpp"
#include "perception/table_plane.hpp"
#include "sensor/ir_saturation.hpp"

namespace flowput::cli {

namespace {

const char* kUsage =
    "usage: flowput doctor [--source SRC] [--calibration F] [--display NAME] [--seconds S]\n"
    "                      [--set k=v] [--fault F] [--rig k=v]\n"
    "Checks the set-up and says what to fix: the camera (found, delivering at its rate), the share of\n"
    "valid depth, the table (found, flat enough), lighting (IR saturation, colour exposure), the\n"
    "projector's display (present, the calibration's resolution, seen by the camera, patterns not\n"
    "washed out), the calibration (same camera and resolution; the 14-frame check: did anything move),\n"
    "and the CPU's headroom for the frame budget.\n"
    "  --source SRC    openni2:any (default), openni2:URI, replay:DIR, or sim:SCENARIO (virtual hardware)\n"
    "  --display NAME  the projector's monitor (window:NAME is opened full-screen); sim for the virtual one;\n"
    "                  default with --calibration: the primary monitor (sim for sim: sources)\n"
    "  --seconds S     how long the camera is watched (2)\n"
    "  --set, --fault, --rig   as for flowput calibrate (the virtual hardware and injected faults)\n"
    "Exit status 0 all checks pass, 1 warnings, 2 failures.\n";

enum class Level { pass, warn, fail, skip };

struct Report {
  int warnings = 0, failures = 0;
  void line(Level l, const std::string& check, const std::string& what, const std::string& fix = "") {
    static const char* tag[] = {"PASS", "WARN", "FAIL", "SKIP"};
    std::printf("%s %-12s %s\n", tag[static_cast<int>(l)], (check + ":").c_str(), what.c_str());
    if (l != Level::pass && !fix.empty()) std::printf("     %-12s fix: %s\n", "", fix.c_str());
    std::fflush(stdout);
    warnings += l == Level::warn;
    failures += l == Level::fail;
  }
};

std::string fmt(const char* f, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c);
  return buf;
}

float valid_share(const DepthImage& d) {
  if (d.empty()) return 0;
  size_t n = 0;
  for (float z : d.data) n += z > 0;
  return static_cast<float>(n) / static_cast<float>(d.data.size());
}

template <typename T>
float share_at_least(const Image<T>& img, double level, const std::function<double(const T&)>& value) {
  if (img.empty()) return 0;
  size_t n = 0;
  for (const T& p : img.data) n += value(p) >= level;
  return static_cast<float>(n) / static_cast<float>(img.data.size());
}

struct Watched {
  std::vector<sensor::SensorFrame> frames;
  double wall_s = 0;
  int gaps = 0;
  std::string error;  // the camera failed or was lost
};

Watched watch(calibration::FrameClock& clock, int frames) {
  Watched w;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    for (int k = 0; k < frames; ++k) w.frames.push_back(clock.grab());
  } catch (const calibration::CaptureError& e) {
    w.error = e.what();
  }
  w.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  w.gaps = clock.gaps();
  return w;
}

void check_camera(Report& rep, const sensor::FrameSource& src, const Watched& w, bool paced) {
  const double rate = src.frame_rate_hz();
  if (!w.error.empty() && w.frames.empty()) {
    rep.line(Level::fail, "camera", w.error,
             "is the camera plugged in (lsusb), powered (Kinect v2: its own supply), and readable by you (udev rules, docs/SETUP.md)?");
    return;
  }
  if (!w.error.empty()) {
    rep.line(Level::fail, "camera", "stopped after " + std::to_string(w.frames.size()) + " frames: " + w.error,
             "a loose cable or a USB port without enough bandwidth: use a USB 3 port of its own, no hub");
    return;
  }
  const double missing = static_cast<double>(w.gaps) / (w.frames.size() + w.gaps);
  const double got_rate = paced && w.wall_s > 0 ? w.frames.size() / w.wall_s : rate * (1 - missing);
  const std::string what = src.describe() + fmt(" delivers %.1f of %.0f frames/s", got_rate, rate) +
                           fmt(" (%.1f %% of the frames missing)", 100 * missing);
  const Level l = missing <= 0.05 ? Level::pass : missing <= 0.2 ? Level::warn : Level::fail;
  rep.line(l, "camera", what, "frames are lost on the way: a USB 3 port of its own (no hub), fewer programs reading the camera, a lighter CPU load");
}

void check_depth(Report& rep, const Watched& w) {
  std::vector<float> shares;
  for (const auto& f : w.frames) shares.push_back(valid_share(f.depth));
  std::nth_element(shares.begin(), shares.begin() + shares.size() / 2, shares.end());
  const float s = shares[shares.size() / 2];
  const Level l = s >= 0.7f ? Level::pass : s >= 0.4f ? Level::warn : Level::fail;
  rep.line(l, "depth", fmt("%.0f %% of the pixels have depth", 100 * s),
           "is the lens covered? The camera must be 0.5-4.5 m from the table, with no direct sunlight; black, shiny or glass "
           "surfaces return no depth");
}

std::optional<perception::TablePlaneFit> check_table(Report& rep, const Watched& w, const DepthImage& mean) {
  const CameraModel& cam = w.frames[0].camera;
  const perception::TablePlaneFit fit = perception::fit_table_plane(depth_to_points(mean, pixel_rays(cam)));
  if (!fit.ok) {
    rep.line(Level::fail, "table", "no table in view: " + fit.reason,
             "aim the camera down at the table so that the table fills most of its view, from 0.7-1.5 m");
    return std::nullopt;
  }
  const float distance = fit.plane_camera.d;
  std::string what = fmt("a plane %.2f m from the camera, %.0f %% of the view, ", distance, 100 * fit.inlier_share) +
                     fmt("%.1f mm rms", 1000 * fit.rms);
  Level l = Level::pass;
  std::string fix;
  if (fit.inlier_share < 0.5f) {
    l = Level::warn;
    fix = "the table covers little of the view: aim the camera at it, or clear it";
  }
  if (fit.rms > 0.003f) {
    l = Level::warn;
    fix = "the table is not flat (or the camera is warming up: wait 20 minutes): the table model follows a warped desk, but "
          "more than 3 mm rms costs recognition";
  }
  if (distance < 0.5f || distance > 2.0f) {
    l = Level::warn;
    fix = "mount the camera 0.7-1.5 m above the table (the depth noise grows with the square of the distance)";
  }
  rep.line(l, "table", what, fix);
  return fit;
}

void check_lighting(Report& rep, const Watched& w) {
  const sensor::SensorFrame& f = w.frames.back();
  if (!f.ir.empty()) {
    const float sat = sensor::ir_saturation(f.ir);  // at the sensor's ceiling, whatever its bit depth
    const Level l = sat <= 0.01f ? Level::pass : sat <= 0.1f ? Level::warn : Level::fail;
    rep.line(l, "ir", fmt("%.1f %% of the IR image saturated", 100 * sat),
             "sunlight or a reflective surface in view: close the blinds, cover glossy surfaces, tilt the camera");
  } else {
    rep.line(Level::skip, "ir", "the source has no IR image");
  }
  if (!f.color.empty()) {
    const auto g = [](const Rgb8& c) { return (c.r + c.g + c.b) / 3.0; };
    const float clipped = share_at_least<Rgb8>(f.color, 250, g);
    double mean = 0;
    for (const Rgb8& c : f.color.data) mean += g(c);
    mean /= static_cast<double>(f.color.data.size());
    Level l = Level::pass;
    std::string fix;
    if (clipped > 0.05f) l = Level::warn, fix = "the colour camera is overexposed: less room light, or a shorter exposure";
    if (mean < 20) l = Level::warn, fix = "the colour image is dark: more room light, or a longer exposure";
    rep.line(l, "colour", fmt("mean grey %.0f, %.1f %% clipped", mean, 100 * clipped), fix);
  } else {
    rep.line(Level::skip, "colour", "the source has no colour image");
  }
}

// CPU seconds of the calling thread: the stage's cost whatever else the machine runs.
double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

void check_cpu(Report& rep, const Watched& w, const Pose& T_table_camera, double rate_hz) {
  const CameraModel& cam = w.frames[0].camera;
  const auto rays = pixel_rays(cam);
  std::vector<double> ms;
  perception::PreprocessScratch scratch;
  for (const auto& f : w.frames) {
    const double t0 = thread_cpu_ms();
    (void)perception::preprocess(f.depth, rays, T_table_camera, {}, scratch);
    ms.push_back(thread_cpu_ms() - t0);
  }
  std::sort(ms.begin(), ms.end());
  const double median = ms[ms.size() / 2], budget = 1000 / rate_hz;
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  double load = 0;
  std::ifstream("/proc/loadavg") >> load;
  // The depth stage is the part of every frame that does not depend on the models; recognition,
  // tracking, touch, layout and rendering share the rest of the budget.
  const double share = median / budget;
  const Level l = share <= 0.33 ? Level::pass : share <= 0.66 ? Level::warn : Level::fail;
  std::string fix = "recognition and touch need the rest of the budget: a faster machine";
  if (load > cores) fix += "; the machine is busy (load " + fmt("%.1f", load) + "): close other programs";
  rep.line(l, "cpu", fmt("the depth stage costs %.1f ms of CPU of the %.1f ms frame budget", median, budget) +
                         fmt(" (median over the frames; load %.1f on %.0f cores)", load, cores),
           fix);
}

}  // namespace

int run_doctor(const std::vector<std::string>& args) {
  std::string source = "openni2:any", calibration_file, display;
  double seconds = 2;
  LiveSourceOptions opt;
  std::vector<std::string> rig;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--source") source = flag_value(args, i);
    else if (a == "--calibration") calibration_file = flag_value(args, i);
    else if (a == "--display") display = flag_value(args, i);
    else if (a == "--seconds") seconds = parse_floats(flag_value(args, i), "--seconds", 1)[0];
    else if (a == "--set") opt.overrides.push_back(flag_value(args, i));
    else if (a == "--fault") opt.faults = flag_value(args, i);
    else if (a == "--rig") rig.push_back(flag_value(args, i));
    else if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else throw UsageError("unknown argument " + a + "\n" + kUsage);
  }
  if (!(seconds > 0 && seconds <= 60)) throw UsageError("--seconds must be in (0, 60]");
  const bool sim = source.rfind("sim:", 0) == 0;
  opt.real_time = !sim;
  Report rep;

  // The camera.
  LiveHardware hw;
  try {
    hw = open_live_hardware(source, "", opt, rig, false);
  } catch (const InputError& e) {
    rep.line(Level::fail, "camera", e.what(),
             sim ? "the scenario or its --set values (docs/SCENARIOS.md)" : "is the camera plugged in and readable (docs/SETUP.md: packages, udev rules)?");
    return 2;
  }
  calibration::FrameClock clock(*hw.camera);
  const double rate = hw.camera->frame_rate_hz() > 0 ? hw.camera->frame_rate_hz() : 30;
  const Watched w = watch(clock, std::max(2, static_cast<int>(std::lround(seconds * rate))));
  check_camera(rep, *hw.camera, w, !sim);
  std::optional<perception::TablePlaneFit> table;
  if (!w.frames.empty()) {
    check_depth(rep, w);
    const DepthImage mean = calibration::mean_depth(w.frames);
    table = check_table(rep, w, mean);
    check_lighting(rep, w);
  }

  // The calibration file.
  std::optional<calibration::Calibration> cal;
  if (!calibration_file.empty()) {
    try {
      cal = calibration::load_calibration(calibration_file);
    } catch (const InputError& e) {
      rep.line(Level::fail, "calibration", e.what(), "flowput calibrate (docs/SETUP.md)");
    }
    if (cal && !w.frames.empty()) {
      const CameraModel& now = w.frames[0].camera;
      if (now.width != cal->camera.width || now.height != cal->camera.height) {
        rep.line(Level::fail, "calibration",
                 calibration_file + " is for a camera of " + std::to_string(cal->camera.width) + "x" + std::to_string(cal->camera.height) +
                     ", the source delivers " + std::to_string(now.width) + "x" + std::to_string(now.height),
                 "another camera or another depth mode: calibrate this one (flowput calibrate)");
        cal.reset();
      } else if (std::abs(now.fx - cal->camera.fx) > 0.05 * cal->camera.fx) {
        rep.line(Level::fail, "calibration",
                 calibration_file + fmt(" is for a camera with fx %.1f, the source's has %.1f", cal->camera.fx, now.fx),
                 "a calibration of another camera: calibrate this one (flowput calibrate)");
        cal.reset();
      }
    }
  }

  // The projector's display: the virtual hardware's, or a full-screen window on the monitor.
  const bool want_display = !display.empty() || cal;
  calibration::PatternDisplay* screen = nullptr;
  std::unique_ptr<calibration::PatternDisplay> window;
  if (want_display && !w.frames.empty() && w.error.empty()) {
    const std::string fix = "name the projector's monitor as the system lists it (--display NAME)";
    if (sim && !display.empty() && display != "sim") {
      std::string there;
      for (const auto& d : list_displays(hw)) there += (there.empty() ? "" : ", ") + d;
      rep.line(Level::fail, "display", "no display '" + display + "' in the virtual hardware; the displays there are: " + there, fix);
    } else if (sim) {
      screen = &hw.rig->display();
    } else {
      try {
        window = std::make_unique<calibration::WindowDisplay>(display);
        screen = window.get();
      } catch (const InputError& e) {
        rep.line(Level::fail, "display", e.what(), fix);
      }
    }
  }
  if (screen) {
    std::string what = screen->describe();
    Level l = Level::pass;
    std::string fix;
    if (cal && (screen->width() != cal->projector.width || screen->height() != cal->projector.height)) {
      l = Level::fail;
      what += " but the calibration is for a projector of " + std::to_string(cal->projector.width) + "x" + std::to_string(cal->projector.height);
      fix = "set the projector's monitor to its native resolution (the calibration's), or calibrate again";
    }
    rep.line(l, "display", what, fix);
    if (l == Level::fail) screen = nullptr, cal.reset();
  }
  if (screen) {
    if (hw.set_auto_exposure) hw.set_auto_exposure(false);
    try {
      const calibration::LatencyResult lat = calibration::measure_latency(clock, *screen);
      rep.line(Level::pass, "projector",
               fmt("the camera sees %.0f %% of its pixels lit, %.0f frames after a switch", 100 * lat.lit_share, lat.latency_frames) +
                   fmt(" (white %.0f, black %.0f)", lat.white_level, lat.black_level));
      // Washed out: white saturating on the lit pixels, or too little between white and black.
      const ColorImage white(screen->width(), screen->height(), Rgb8{255, 255, 255});
      const calibration::SequenceCapture wb =
          calibration::capture_sequence(clock, *screen, {white, ColorImage(screen->width(), screen->height(), Rgb8{})}, false,
                                        lat.latency_frames + 1);
      int lit = 0, sat = 0;
      for (size_t i = 0; i < wb.capture.images[0].data.size(); ++i) {
        const int g = calibration::grey(wb.capture.images[0].data[i]), b = calibration::grey(wb.capture.images[1].data[i]);
        if (g - b >= 12) ++lit, sat += g >= 250;
      }
      const float sat_share = lit ? static_cast<float>(sat) / lit : 0.f;
      const double contrast = lat.white_level - lat.black_level;
      Level l = Level::pass;
      std::string fix;
      if (contrast < 25) l = Level::warn, fix = "the patterns are faint: a darker room, a brighter projector, a longer exposure";
      if (sat_share > 0.15f)
        l = Level::fail, fix = "the patterns are washed out: a shorter exposure or less gain, a dimmer projector or room, lower gamma";
      rep.line(l, "patterns", fmt("white - black %.0f grey levels, %.0f %% of the lit pixels saturate under white", contrast, 100 * sat_share), fix);
      if (cal) {
        const calibration::CheckConfig cc;
        const auto seq = calibration::check_sequence(screen->width(), screen->height(), cc.patterns.check_bits);
        const calibration::SequenceCapture s = calibration::capture_sequence(clock, *screen, seq, false, lat.latency_frames + 1);
        calibration::PatternCapture cap = s.capture;
        cap.name = source;
        const calibration::CheckResult r = calibration::check_calibration(*cal, cap, cc);
        if (!r.ok) {
          rep.line(Level::fail, "calibration", "the check could not be made: " + r.reason, "flowput calibrate again");
        } else if (r.camera_moved || r.projector_moved) {
          rep.line(Level::fail, "calibration",
                   std::string(r.camera_moved ? "CAMERA_MOVED" : "PROJECTOR_MOVED") +
                       fmt(": the stored model is %.2f px off now (median); the projector moved %.1f mm, %.2f deg", r.median_px,
                           1000 * r.projector_shift_m, r.projector_rotation_deg),
                   "something moved since the calibration: fix the mounts, then flowput calibrate again");
        } else {
          rep.line(Level::pass, "calibration",
                   calibration_file + fmt(" still holds: %.2f px median, projector within %.2f mm, %.3f deg", r.median_px,
                                          1000 * r.projector_shift_m, r.projector_rotation_deg));
        }
      }
    } catch (const calibration::CaptureError& e) {
      rep.line(Level::fail, "projector", e.what(), "show the window on the projector's monitor (--display NAME); projector on, lens cap off");
    }
    screen->show(ColorImage(screen->width(), screen->height(), Rgb8{}));
  } else if (!want_display) {
    rep.line(Level::skip, "display", "no --display or --calibration given");
  }

  if (!w.frames.empty()) {
    const Pose T_table_camera = table ? table->T_camera_table.inverse() : Pose::Identity();
    check_cpu(rep, w, T_table_camera, rate);
  }
  std::printf("%s: %d failure(s), %d warning(s)\n", rep.failures ? "FAILED" : rep.warnings ? "WARNINGS" : "OK", rep.failures, rep.warnings);
  return rep.failures ? 2 : rep.warnings ? 1 : 0;
}

FLOWPUT_COMMAND(doctor, "doctor", "doctor [--source SRC] [--calibration F] [--display NAME]",
                "check the camera, table, light, projector and calibration; say what to fix", 16, run_doctor);

}  // namespace flowput::cli
