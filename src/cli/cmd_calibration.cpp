// flowput calibrate: camera <-> projector calibration from Gray codes (docs/CALIBRATION.md), and
// --check: re-validating a stored calibration with a short pattern sequence.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>

#include "calibration/calibrate.hpp"
#include "calibration/check.hpp"
#include "calibration/empty_table.hpp"
#include "calibration/live_calibration.hpp"
#include "calibration/residual_plot.hpp"
#include "calibration/virtual_rig.hpp"
#include "calibration/window_display.hpp"
#include "cli/commands.hpp"
#include "cli/live_source.hpp"
#include "cli/progress.hpp"
#include "core/error.hpp"
#include "io/bop_scene.hpp"
#include "io/image_io.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"

namespace flowput::cli {

namespace {

const char* kUsage =
    "usage: flowput calibrate --source SRC [--source SRC ...] --out calib.yaml [--report report.png]\n"
    "       flowput calibrate --check calib.yaml --source SRC\n"
    "       flowput calibrate --record DIR --source sim:SCENARIO [--check-sequence]\n"
    "       flowput calibrate --source LIVE --projector window:NAME|sim [--views N] [--out calib.yaml]\n"
    "                         [--record DIR] [--yes] [--fault F] [--rig key=value ...]\n"
    "SRC is sim:SCENARIO (a shipped name or a YAML file) or replay:DIR (a recording of the patterns,\n"
    "see docs/CALIBRATION.md). Several --source give several views (objects moved between them).\n"
    "  --set key=value   changes a value of every sim scenario (docs/SCENARIOS.md), e.g.\n"
    "                    --set projector.brightness=0.1 or --set projector.position=[0.01,-0.1,2.35]\n"
    "  --seed S          the simulator's seed\n"
    "  --report F.png    a picture of the residuals over the projector image\n"
    "  --check F         re-validates F against the current scene (14 patterns) and says whether the\n"
    "                    camera or the projector has moved; exit status 3 when one has\n"
    "  --record DIR      writes what the camera sees under the patterns as a BOP scene (a replay:\n"
    "                    source); --check-sequence records the short check sequence instead\n"
    "Live (--projector): LIVE is openni2:URI (openni2:any) with --projector window:NAME (a full-screen\n"
    "window on the monitor NAME), or sim:SCENARIO with --projector sim (the virtual hardware: projector\n"
    "latency with jitter, dropped frames, auto-exposure, warm-up). The loop measures the projector's\n"
    "latency, shows each pattern and takes the first frame wholly after it (retaken when it does not\n"
    "fit its inverse), asks (terminal and table) to move the targets between --views N views (2) and\n"
    "to clear the table at the end, then writes --out (calib.yaml), its report (OUT_report.png), and\n"
    "the empty-table capture OUT_empty_table/ (a BOP depth recording and mean_depth.png) and the\n"
    "per-pixel table model learned from it, OUT_table_model.bin (serve --table-model).\n"
    "  --yes             does not wait for Enter (scripts, the virtual hardware)\n"
    "  --record DIR      keeps the captured views as DIR/view_K (replay: sources for later)\n"
    "  --fault F         injects camera faults (frame numbers, comma-separated): lost:A-B, drop:K,\n"
    "                    covered:A-B (the lens covered), unpaired:A-B (no colour and IR)\n"
    "  --rig key=value   the virtual hardware: latency_min, latency_max (frames), drop (0..1),\n"
    "                    auto_exposure (0/1), drift_px, warmup_s, seed\n"
    "  --keep-auto-exposure   does not switch the camera's auto-exposure off\n"
    "Prints the reprojection error (median, p95), the coverage of the projector image and the\n"
    "diagnoses (SCENE_TOO_FLAT, PATTERNS_TOO_DARK, PATTERNS_WASHED_OUT, LOW_COVERAGE) with what to do.\n"
    "Exit status 2 when no calibration could be made.\n";

constexpr const char* kPatternsFile = "flowput_patterns.json";

struct View {
  calibration::PatternCapture capture;
  std::optional<Pose> T_table_camera;       // when the source knows the table frame
  std::optional<Pose> true_T_table_projector;  // the simulator's truth
  std::optional<CameraModel> true_projector;
  int projector_width = 0, projector_height = 0;
};

enum class Sequence { full, check };

std::vector<ColorImage> patterns_for(Sequence s, int w, int h, int check_bits) {
  return s == Sequence::full ? calibration::gray_code_sequence(w, h) : calibration::check_sequence(w, h, check_bits);
}

sim::Scenario load_sim(const std::string& name, const std::vector<std::string>& overrides, long long seed) {
  sim::Scenario sc = sim::load_scenario(sim::resolve_scenario(name), overrides);
  if (seed >= 0) sc.seed = static_cast<std::uint64_t>(seed);
  if (!sc.projector.enabled) throw InputError(name, "the scenario's projector is disabled (projector.enabled: false)");
  for (const auto& o : sc.objects)
    if (o.path) throw InputError(name, "object '" + o.name + "' moves (has a path): calibration needs a static scene");
  if (!sc.hands.empty()) throw InputError(name, "the scenario has hands: calibration needs a static scene");
  return sc;
}

View capture_source(const std::string& src, const std::vector<std::string>& overrides, long long seed, Sequence seq,
                    int check_bits) {
  View v;
  if (src.rfind("sim:", 0) == 0) {
    sim::Simulator s(load_sim(src.substr(4), overrides, seed));
    v.projector_width = s.projector_camera().width;
    v.projector_height = s.projector_camera().height;
    const auto patterns = patterns_for(seq, v.projector_width, v.projector_height, check_bits);
    Progress progress("capture " + src, patterns.size());
    // As calibration::capture_sim (not linked here: the CLI links the modules only), a pattern at
    // a time for the progress bar.
    v.capture.name = src;
    v.capture.camera = s.depth_camera();
    BopFrame f;
    for (size_t k = 0; k < patterns.size(); ++k) {
      s.set_projector_image(patterns[k]);
      s.frame(static_cast<int>(k), f);
      v.capture.images.push_back(f.rgb);
      v.capture.depth.push_back(f.depth);
      progress.update(k + 1);
    }
    v.T_table_camera = s.T_table_camera();
    v.true_T_table_projector = s.T_table_projector();
    v.true_projector = s.projector_camera();
    return v;
  }
  if (src.rfind("replay:", 0) == 0) {
    const std::filesystem::path dir = src.substr(7);
    const std::filesystem::path pf = dir / kPatternsFile;
    std::ifstream f(pf);
    if (!f) throw InputError(pf.string(), "cannot open: a replay: source needs the pattern list of a recording (docs/CALIBRATION.md)");
    nlohmann::json j;
    try {
      f >> j;
      v.projector_width = j.at("projector_width").get<int>();
      v.projector_height = j.at("projector_height").get<int>();
      const std::string kind = j.at("sequence").get<std::string>();
      if (kind != (seq == Sequence::full ? "graycode" : "check"))
        throw InputError(pf.string(), "'sequence' is '" + kind + "', this needs '" + (seq == Sequence::full ? "graycode" : "check") +
                                          "' (record with" + (seq == Sequence::full ? "out" : "") + " --check-sequence)");
      if (seq == Sequence::check && j.at("check_bits").get<int>() != check_bits)
        throw InputError(pf.string(), "'check_bits' must be " + std::to_string(check_bits));
    } catch (const nlohmann::json::exception& e) {
      throw InputError(pf.string(), std::string("malformed pattern list: ") + e.what());
    }
    const BopScene scene = BopScene::open(dir);
    const size_t n = patterns_for(seq, v.projector_width, v.projector_height, check_bits).size();
    if (scene.num_frames() != n)
      throw InputError(dir.string(), "the recording has " + std::to_string(scene.num_frames()) + " frames, the sequence " +
                                         std::to_string(n) + " (frame i must show pattern i)");
    v.capture.name = src;
    Progress progress("read " + src, n);
    for (size_t k = 0; k < n; ++k) {
      BopFrame fr = scene.read_frame(k);
      if (fr.rgb.empty() || fr.depth.empty())
        throw InputError(dir.string(), "frame " + std::to_string(fr.image_id) + " lacks its rgb or depth image");
      v.capture.camera = fr.camera;
      v.capture.images.push_back(std::move(fr.rgb));
      v.capture.depth.push_back(std::move(fr.depth));
      progress.update(k + 1);
    }
    if (scene.info().depth_camera.width > 0) v.capture.camera = scene.info().depth_camera;
    if (!scene.info().T_camera_table.isApprox(Pose::Identity())) v.T_table_camera = scene.info().T_camera_table.inverse();
    if (scene.info().projector) {
      v.true_projector = scene.info().projector;
      v.true_T_table_projector = scene.info().T_table_projector;
    }
    return v;
  }
  throw UsageError("--source expects sim:SCENARIO or replay:DIR, got '" + src + "'");
}

int record(const std::string& src, const std::string& out, const std::vector<std::string>& overrides, long long seed, Sequence seq,
           int check_bits) {
  if (src.rfind("sim:", 0) != 0) throw UsageError("--record needs a sim: source");
  sim::Simulator s(load_sim(src.substr(4), overrides, seed));
  const int w = s.projector_camera().width, h = s.projector_camera().height;
  const auto patterns = patterns_for(seq, w, h, check_bits);
  BopSceneWriter writer(out, s.scene_info());
  Progress progress("record " + src, patterns.size());
  BopFrame f;
  for (size_t k = 0; k < patterns.size(); ++k) {
    s.set_projector_image(patterns[k]);
    s.frame(static_cast<int>(k), f);
    writer.write(f);
    progress.update(k + 1);
  }
  writer.finish();
  nlohmann::json j = {{"sequence", seq == Sequence::full ? "graycode" : "check"},
                      {"projector_width", w},
                      {"projector_height", h},
                      {"check_bits", check_bits},
                      {"frames", patterns.size()},
                      {"note", "frame i (image id i) shows pattern i of the sequence; docs/CALIBRATION.md"}};
  std::ofstream(std::filesystem::path(out) / kPatternsFile) << j.dump(2) << "\n";
  std::printf("recorded %zu pattern frames of %s to %s\n", patterns.size(), src.c_str(), out.c_str());
  return 0;
}

void print_diagnoses(const std::vector<calibration::Diagnosis>& ds) {
  if (ds.empty()) {
    std::printf("diagnoses: none\n");
    return;
  }
  for (const auto& d : ds)
    std::printf("%s %s: %s\n    what to do: %s\n", d.fatal ? "ERROR" : "WARNING", d.name.c_str(), d.what.c_str(), d.todo.c_str());
}


// ---------------------------------------------------------------------------------------------
// Live calibration (--projector): the loop of calibration/live_calibration.hpp on a real camera
// and window, or on the virtual hardware.

void write_pattern_list(const std::filesystem::path& dir, const char* kind, int w, int h, int check_bits, size_t frames) {
  nlohmann::json j = {{"sequence", kind},
                      {"projector_width", w},
                      {"projector_height", h},
                      {"check_bits", check_bits},
                      {"frames", frames},
                      {"note", "frame i (image id i) shows pattern i of the sequence; docs/CALIBRATION.md"}};
  std::ofstream(dir / kPatternsFile) << j.dump(2) << "\n";
}

// A captured view as a BOP scene that `--source replay:DIR` calibrates from again.
void write_view(const std::filesystem::path& dir, const calibration::SequenceCapture& v, const BopSceneInfo& info, int w, int h,
                int check_bits) {
  BopSceneWriter writer(dir, info);
  BopFrame f;
  for (size_t k = 0; k < v.capture.images.size(); ++k) {
    if (v.capture.images[k].empty()) break;  // a view cut short
    f.image_id = static_cast<int>(k);
    f.timestamp_s = v.timestamps_s[k];
    f.camera = v.capture.camera;
    f.rgb = v.capture.images[k];
    f.depth = v.pattern_depth[k];
    writer.write(f);
  }
  writer.finish();
  write_pattern_list(dir, "graycode", w, h, check_bits, v.capture.images.size());
}

// The empty table for the table model: its depth frames as a BOP recording and their mean.
void write_empty_table(const std::filesystem::path& dir, const std::vector<sensor::SensorFrame>& frames, const BopSceneInfo& info) {
  BopSceneWriter writer(dir, info);
  BopFrame f;
  for (size_t k = 0; k < frames.size(); ++k) {
    to_bop_frame(frames[k], static_cast<int>(k), f);
    f.rgb = {};
    f.ir = {};
    writer.write(f);
  }
  writer.finish();
  write_depth_png((dir / "mean_depth.png").string(), calibration::mean_depth(frames), info.depth_scale_mm);
}

// The per-pixel table model from the empty table, in the calibration's table frame. A capture it
// cannot be learned from is a warning: the calibration itself stands, and serve learns the table
// from its first frames instead.
void write_table_model(const std::filesystem::path& file, const std::vector<sensor::SensorFrame>& frames,
                       const calibration::Calibration& cal) {
  try {
    Pose T = cal.T_table_camera;
    const perception::TableModel model = calibration::learn_empty_table(frames, T);
    model.save(file.string());
    const perception::TableStatus& s = model.status();
    std::printf("wrote %s (the table model: %.0f %% of the image learned, %.0f %% modelled; serve --table-model %s)\n", file.c_str(),
                100 * s.learned_share, 100 * s.modelled_share, file.c_str());
  } catch (const InputError& e) {
    std::fprintf(stderr, "flowput calibrate: WARNING no table model written (%s); serve learns the table from its first frames\n", e.what());
  }
}

std::filesystem::path with_suffix(const std::filesystem::path& out, const std::string& suffix) {
  return out.parent_path() / (out.stem().string() + suffix);
}

struct LiveArgs {
  std::string source, projector, out = "calib.yaml", report, record_dir, faults;
  std::vector<std::string> overrides, rig;
  int views = 2;
  bool wait = true, keep_auto_exposure = false;
};

void print_result(const calibration::CalibrationResult& r, const std::optional<Pose>& true_T, const std::optional<CameraModel>& true_p);

int run_live(const LiveArgs& a) {
  LiveSourceOptions opt;
  opt.overrides = a.overrides;
  opt.faults = a.faults;
  opt.real_time = a.source.rfind("sim:", 0) != 0;  // the virtual hardware runs as fast as it can
  LiveHardware hw = open_live_hardware(a.source, a.projector, opt, a.rig, a.wait);
  std::printf("live calibration: camera %s, projector %s, %d view(s)\n", hw.camera->describe().c_str(), hw.display->describe().c_str(),
              a.views);
  calibration::LivePrompt prompt;
  prompt.say = [](const std::string& text) {
    std::printf("%s\n", text.c_str());
    std::fflush(stdout);
  };
  prompt.wait = hw.arrange;
  calibration::LiveCalibrationConfig cfg;
  cfg.views = a.views;
  const std::function<bool(bool)> ae = a.keep_auto_exposure ? std::function<bool(bool)>{} : hw.set_auto_exposure;
  const calibration::LiveCalibrationResult live = calibration::run_live_calibration(*hw.camera, *hw.display, prompt, cfg, ae);
  const int w = hw.display->width(), h = hw.display->height();
  const int bits = calibration::CheckConfig{}.patterns.check_bits;
  BopSceneInfo info = recording_info(*hw.camera);
  if (hw.rig) {
    info.projector = hw.rig->true_projector();
    info.T_table_projector = hw.rig->true_T_table_projector();
  }
  if (!a.record_dir.empty()) {
    for (size_t v = 0; v < live.views.size(); ++v) {
      const auto dir = std::filesystem::path(a.record_dir) / ("view_" + std::to_string(v));
      write_view(dir, live.views[v], info, w, h, bits);
      std::printf("recorded view %zu to %s (replay:%s)\n", v + 1, dir.c_str(), dir.c_str());
    }
  }
  std::printf("camera: %d frames taken, %d missing (dropped by the camera)\n", live.camera_frames, live.camera_gaps);
  if (!live.captured) {
    std::fprintf(stderr, "flowput calibrate: %s\n", live.error.c_str());
    std::fprintf(stderr, "flowput calibrate: %zu complete view(s) were captured%s\n", live.views.size(),
                 a.record_dir.empty() ? " (give --record DIR to keep them)" : " and are kept");
    return 1;
  }
  std::optional<Pose> true_T;
  std::optional<CameraModel> true_p;
  if (hw.rig) true_T = hw.rig->true_T_table_projector(), true_p = hw.rig->true_projector();
  const calibration::CalibrationResult& r = live.result;
  print_result(r, true_T, true_p);
  const std::filesystem::path out(a.out);
  const std::string report = a.report.empty() ? with_suffix(out, "_report.png").string() : a.report;
  calibration::write_residual_plot(report, r);
  std::printf("wrote %s\n", report.c_str());
  if (!r.ok) return 2;
  calibration::save_calibration(out, r.calibration);
  std::printf("wrote %s\n", out.c_str());
  const auto empty_dir = with_suffix(out, "_empty_table");
  std::filesystem::remove_all(empty_dir);
  write_empty_table(empty_dir, live.empty_table, info);
  std::printf("wrote %s (%zu depth frames of the empty table and mean_depth.png)\n", empty_dir.c_str(), live.empty_table.size());
  write_table_model(with_suffix(out, "_table_model.bin"), live.empty_table, r.calibration);
  return 0;
}

void print_result(const calibration::CalibrationResult& r, const std::optional<Pose>& true_T, const std::optional<CameraModel>& true_p) {
  std::printf("calibration from %zu view(s): %zu correspondences", r.pattern_stats.size(), r.correspondences.size());
  if (r.ok) {
    const auto used = std::count_if(r.solution.residual_px.begin(), r.solution.residual_px.end(), [](double e) { return std::isfinite(e); });
    std::printf(", %ld used by the solver, %d inliers", static_cast<long>(used), r.solution.inliers);
  }
  std::printf("\n");
  for (const auto& ps : r.pattern_stats)
    std::printf("  %s: %.0f %% of the camera lit, %.0f %% of that decoded, contrast %.0f, black %.0f, saturated %.0f %%\n",
                ps.view.c_str(), 100 * ps.lit_share, 100 * ps.decoded_share, ps.median_contrast, ps.median_black,
                100 * ps.saturated_share);
  std::printf("  points off the table plane: %.0f %%\n", 100 * r.off_plane_share);
  if (r.ok) {
    const auto& p = r.calibration.projector;
    std::printf("  reprojection error: median %.3f px, p95 %.3f px (target: median <= 0.5 px)\n", r.median_px, r.p95_px);
    std::printf("  coverage: %.0f %% of the projector image\n", 100 * r.coverage);
    std::printf("  projector %dx%d: fx %.2f fy %.2f cx %.2f cy %.2f (sigma fx %.2f) k1 %.5f k2 %.5f\n", p.width, p.height, p.fx, p.fy,
                p.cx, p.cy, r.solution.fx_sigma_px, p.distortion.k1, p.distortion.k2);
    if (true_T && true_p) {
      const Pose& T = *true_T;
      std::printf("  against the truth: pose %.2f mm, %.3f deg; fx %+.2f px (target: 2 mm, 0.2 deg)\n",
                  1000 * translation_distance(T, r.calibration.T_table_projector),
                  rotation_distance(T, r.calibration.T_table_projector) * 180 / M_PI, p.fx - true_p->fx);
    }
    std::printf("  time: decode %.2f s, solve %.2f s\n", r.seconds_decode, r.seconds_solve);
  }
  print_diagnoses(r.diagnoses);
}

}  // namespace

int run_calibrate(const std::vector<std::string>& args) {
  std::vector<std::string> sources, overrides;
  std::string out, report, check, record_dir;
  long long seed = -1;
  bool check_sequence = false;
  LiveArgs live;
  bool out_given = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--projector") live.projector = flag_value(args, i);
    else if (a == "--views") live.views = parse_int(flag_value(args, i), "--views", 1, 20);
    else if (a == "--yes") live.wait = false;
    else if (a == "--fault") live.faults = flag_value(args, i);
    else if (a == "--rig") live.rig.push_back(flag_value(args, i));
    else if (a == "--keep-auto-exposure") live.keep_auto_exposure = true;
    else if (a == "--source") sources.push_back(flag_value(args, i));
    else if (a == "--out") out = flag_value(args, i), out_given = true;
    else if (a == "--report") report = flag_value(args, i);
    else if (a == "--check") check = flag_value(args, i);
    else if (a == "--record") record_dir = flag_value(args, i);
    else if (a == "--check-sequence") check_sequence = true;
    else if (a == "--set") overrides.push_back(flag_value(args, i));
    else if (a == "--seed") seed = parse_int(flag_value(args, i), "--seed", 0, 2147483647);
    else if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else throw UsageError("unknown argument " + a + "\n" + kUsage);
  }
  if (sources.empty()) throw UsageError(std::string("--source is required\n") + kUsage);
  const calibration::CheckConfig check_cfg;
  const int bits = check_cfg.patterns.check_bits;
  if (!live.projector.empty()) {
    if (sources.size() != 1) throw UsageError("a live calibration (--projector) takes one --source");
    if (!check.empty()) throw UsageError("--check with --projector: use flowput doctor --calibration F --display NAME");
    live.source = sources[0];
    if (out_given) live.out = out;
    live.report = report;
    live.record_dir = record_dir;
    live.overrides = overrides;
    return run_live(live);
  }
  if (!live.faults.empty() || !live.rig.empty()) throw UsageError("--fault and --rig are for a live calibration (--projector)");
  if (!record_dir.empty()) {
    if (sources.size() != 1) throw UsageError("--record takes one --source");
    return record(sources[0], record_dir, overrides, seed, check_sequence ? Sequence::check : Sequence::full, bits);
  }

  if (!check.empty()) {
    if (sources.size() != 1) throw UsageError("--check takes one --source");
    const calibration::Calibration stored = calibration::load_calibration(check);
    const View v = capture_source(sources[0], overrides, seed, Sequence::check, bits);
    if (v.projector_width != stored.projector.width || v.projector_height != stored.projector.height)
      throw InputError(check, "the stored projector is " + std::to_string(stored.projector.width) + "x" +
                                  std::to_string(stored.projector.height) + ", the source's " + std::to_string(v.projector_width) +
                                  "x" + std::to_string(v.projector_height));
    const CameraModel& cam = v.capture.camera;
    if (cam.width != stored.camera.width || cam.height != stored.camera.height)
      throw InputError(check, "the calibration is for a camera of " + std::to_string(stored.camera.width) + "x" +
                                  std::to_string(stored.camera.height) + ", " + sources[0] + " delivers " + std::to_string(cam.width) + "x" +
                                  std::to_string(cam.height) + " (another camera or depth mode: calibrate it)");
    const calibration::CheckResult r = calibration::check_calibration(stored, v.capture, check_cfg);
    if (!r.ok) {
      std::printf("check failed: %s\n", r.reason.c_str());
      return 2;
    }
    std::printf("check of %s against %s: %d points\n", check.c_str(), sources[0].c_str(), r.points);
    std::printf("  stored model's error now: median %.3f px, p95 %.3f px\n", r.median_px, r.p95_px);
    std::printf("  projector re-solved: moved %.2f mm, %.3f deg relative to the camera\n", 1000 * r.projector_shift_m,
                r.projector_rotation_deg);
    std::printf("  table plane: tilt %.3f deg, offset %.2f mm\n", r.plane_tilt_deg, 1000 * r.plane_offset_m);
    std::fputs(r.summary.c_str(), stdout);
    return r.camera_moved || r.projector_moved ? 3 : 0;
  }

  if (out.empty()) throw UsageError(std::string("--out is required\n") + kUsage);
  std::vector<View> views;
  std::vector<calibration::PatternCapture> captures;
  for (const auto& s : sources) {
    views.push_back(capture_source(s, overrides, seed, Sequence::full, bits));
    if (views.back().projector_width != views[0].projector_width || views.back().projector_height != views[0].projector_height)
      throw InputError(s, "the projector's size differs from the first source's");
    captures.push_back(views.back().capture);
  }
  calibration::CalibrationConfig cfg;
  cfg.projector_width = views[0].projector_width;
  cfg.projector_height = views[0].projector_height;
  const calibration::CalibrationResult r = calibration::calibrate(captures, views[0].T_table_camera, cfg);
  print_result(r, views[0].true_T_table_projector, views[0].true_projector);
  if (!report.empty()) {
    calibration::write_residual_plot(report, r);
    std::printf("wrote %s\n", report.c_str());
  }
  if (!r.ok) return 2;
  calibration::save_calibration(out, r.calibration);
  std::printf("wrote %s\n", out.c_str());
  return 0;
}

FLOWPUT_COMMAND(calibrate, "calibrate",
                "calibrate --source SRC --projector window:NAME|sim [--views N] | --source sim:S|replay:DIR ... --out F | --check F --source SRC",
                "camera-projector calibration from Gray codes; re-check a stored one", 60, run_calibrate);

}  // namespace flowput::cli
