// flowput scan: an unknown object on the table, turned and laid on other sides by the user, fused
// into a point-cloud model (perception/scan.hpp) that recognize and track accept like a mesh.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>

#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "cli/scene_input.hpp"
#include "core/error.hpp"
#include "io/bop_scene.hpp"
#include "io/cloud_io.hpp"
#include "perception/scan.hpp"
#include "sim/simulator.hpp"

namespace flowput::cli {

namespace {

const char* kScanUsage =
    "usage: flowput scan SOURCE --out model.ply [--frames A:B] [--voxel MM] [--min-views N] [--global-rounds N] [--verbose]\n"
    "Scans one unknown object on an otherwise empty table while it is turned and laid down on\n"
    "other sides, and writes the fused point cloud with normals (binary PLY, metres, z up, base\n"
    "on z = 0) that recognize and track take as a model (--model NAME=model.ply).\n"
    "  SOURCE        DIR of a BOP scene (its table plane, or one fitted to frame A), or sim:SCENARIO\n"
    "                (a shipped scenario name or a YAML file, e.g. sim:scan_toy_car)\n"
    "  --out F       the model file to write (required)\n"
    "  --frames A:B  frames A to B-1 only (default: all)\n"
    "  --voxel MM    cell of the fused cloud in millimetres (default 2)\n"
    "  --min-views N fused frames needed (default 3)\n"
    "  --global-rounds N  re-align every rest to all the others N times before the final fusion\n"
    "                (default 0: off; it did not help in the simulator, docs/SCAN.md)\n"
    "  --verbose     one line per frame on stderr: status, overlap, why skipped\n"
    "Frames without exactly one object off the image border are skipped and counted; frames that no\n"
    "pose aligns to the model so far are deferred and retried at the end against all other views.\n"
    "Keep hands out of the view while it records; place the object away from the centre of the\n"
    "view so that the camera sees its sides (docs/SCAN.md).\n";

float parse_float(const std::string& text, const std::string& flag) {
  try {
    size_t used = 0;
    const float v = std::stof(text, &used);
    if (used != text.size() || !std::isfinite(v)) throw std::invalid_argument(text);
    return v;
  } catch (const std::exception&) {
    throw UsageError(flag + " expects a number, got '" + text + "'");
  }
}

}  // namespace

int run_scan(const std::vector<std::string>& args) {
  std::string source, out, frames_arg;
  perception::ScanConfig cfg;
  bool verbose = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--out") out = flag_value(args, i);
    else if (a == "--frames") frames_arg = flag_value(args, i);
    else if (a == "--voxel") {
      const float mm = parse_float(flag_value(args, i), "--voxel");
      if (!(mm >= 0.5f && mm <= 20.0f)) throw UsageError("--voxel: 0.5 to 20 mm");
      cfg.voxel = mm * 1e-3f;
    } else if (a == "--min-views") cfg.min_views = parse_int(flag_value(args, i), "--min-views", 1, 100000);
    else if (a == "--global-rounds") cfg.global_rounds = parse_int(flag_value(args, i), "--global-rounds", 0, 20);
    else if (a == "--verbose" || a == "-v") verbose = true;
    else if (a == "-h" || a == "--help") {
      std::fputs(kScanUsage, stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-') throw UsageError("unknown option " + a + "\n" + kScanUsage);
    else if (source.empty()) source = a;
    else throw UsageError("unexpected argument " + a + "\n" + kScanUsage);
  }
  if (source.empty()) throw UsageError(std::string("SOURCE is required\n") + kScanUsage);
  if (out.empty()) throw UsageError(std::string("--out is required\n") + kScanUsage);

  // The source: a simulator scenario or a recorded BOP scene.
  std::unique_ptr<sim::Simulator> simulator;
  std::optional<BopScene> scene;
  size_t total = 0;
  CameraModel camera;
  Pose T_table_camera;
  if (source.rfind("sim:", 0) == 0) {
    const std::string name = source.substr(4);
    if (name.empty()) throw UsageError("sim: needs a scenario name or YAML file, e.g. sim:scan_toy_car");
    simulator = std::make_unique<sim::Simulator>(sim::load_scenario(sim::resolve_scenario(name)));
    total = static_cast<size_t>(simulator->num_frames());
    camera = simulator->depth_camera();
    T_table_camera = simulator->T_table_camera();
  } else {
    if (!std::filesystem::is_directory(source)) throw InputError(source, "not a BOP scene directory (or use sim:SCENARIO)");
    scene = BopScene::open(source);
    total = scene->num_frames();
    if (total == 0) throw InputError(source, "the scene has no frames");
    camera = scene->read_frame(0).camera;
    T_table_camera = camera_table(*scene).inverse();
  }
  size_t first = 0, last = total;
  if (!frames_arg.empty()) {
    const auto colon = frames_arg.find(':');
    if (colon == std::string::npos) throw UsageError("--frames expects A:B, got '" + frames_arg + "'");
    first = static_cast<size_t>(parse_int(frames_arg.substr(0, colon), "--frames A", 0, static_cast<long long>(total) - 1));
    last = colon + 1 == frames_arg.size() ? total
                                          : static_cast<size_t>(parse_int(frames_arg.substr(colon + 1), "--frames B", static_cast<long long>(first) + 1,
                                                                          static_cast<long long>(total)));
  }

  perception::Scanner scanner(camera, T_table_camera, cfg);
  Progress progress("scan " + source, last - first);
  std::map<std::string, int> skipped;
  std::map<std::string, std::string> example;
  BopFrame f;
  double ms = 0;
  for (size_t i = first; i < last; ++i) {
    if (simulator) simulator->frame(static_cast<int>(i), f);
    else f = scene->read_frame(i);
    const perception::ScanFrameResult r = scanner.add_frame(f.depth);
    ms += r.time_ms;
    if (!r.fused()) {
      ++skipped[to_string(r.status)];
      example.emplace(to_string(r.status), r.reason);
    }
    if (verbose)
      std::fprintf(stderr, "frame %zu: %s, %d points, overlap %.0f %%, %.1f ms%s%s\n", i, to_string(r.status), r.points, 100.0 * r.overlap, r.time_ms,
                   r.reason.empty() ? "" : ": ", r.reason.c_str());
    progress.update(i + 1 - first);
  }
  for (const auto& [status, n] : skipped)
    std::fprintf(stderr, "scan: %d frame%s %s%s (%s)\n", n, n == 1 ? "" : "s", status == "deferred" ? "" : "skipped as ", status.c_str(),
                 example[status].c_str());
  if (skipped.count("deferred") || cfg.global_rounds > 0)
    std::fprintf(stderr, "scan: %s ...\n", cfg.global_rounds > 0 ? "re-aligning the rests, retrying deferred views" : "retrying deferred views");
  const perception::ScanResult result = scanner.finish();  // InputError: too few views
  if (result.deferred > 0)
    std::fprintf(stderr, "scan: %d of %d deferred frames fused after all other views%s%s\n", result.deferred_fused, result.deferred,
                 result.deferred_reason.empty() ? "" : "; left out: ", result.deferred_reason.c_str());
  save_ply_cloud(out, result.cloud);
  const Aabb box = [&] {
    Aabb b;
    for (const auto& p : result.cloud.points) b.extend(p);
    return b;
  }();
  std::printf("scan: %d of %d frames fused (%d after a search) in %d rests, %zu points, %.1f x %.1f x %.1f cm, %d outlier cells removed, "
              "%.0f ms a frame; wrote %s\n",
              result.views, result.frames, result.relocations, result.rests, result.cloud.size(), box.size().x() * 100, box.size().y() * 100, box.size().z() * 100,
              result.removed_outliers, ms / std::max(1, result.frames), out.c_str());
  return 0;
}

FLOWPUT_COMMAND(scan, "scan", "scan DIR|sim:SCENARIO --out model.ply [--frames A:B] [--voxel MM]", "scan a new tangible into a model", 43,
                run_scan);

}  // namespace flowput::cli
