// flowput record: any source (a live camera, the simulator, a replay) into a BOP recording that
// `replay:DIR` plays back (docs/RECORDINGS.md), safe against Ctrl-C and a full disk.
//
// Frames go to disk as they come (BopSceneWriter: images at once, the per-frame JSON records
// appended to .part files and flushed). Ctrl-C (SIGINT, SIGTERM) stops the loop at the next frame
// and completes the scene, so what was recorded is a readable scene. A write that fails (a full
// disk, a file-size limit) ends the run with the file and the reason; the frame that failed is
// removed, the frames before it are kept as a readable scene when they can be completed, and the
// scene is left marked unfinished (scene_camera.json.part, no scene_camera.json) when they
// cannot. A source that is lost or fails ends the run the same way, keeping what was recorded.
// A frame the scene cannot hold (one without the colour or IR that the first frame had) is left
// out with a message, and the run goes on.
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <unistd.h>

#include "cli/commands.hpp"
#include "cli/live_source.hpp"
#include "core/error.hpp"

namespace flowput::cli {

namespace {

const char* kUsage =
    "usage: flowput record SOURCE --out DIR [--seconds S | --frames N] [--fault F] [--set k=v] [--no-pacing]\n"
    "Records SOURCE (openni2:URI, openni2:any, sim:SCENARIO, replay:DIR) into the BOP scene DIR: depth,\n"
    "colour and IR as the source has them, timestamps and the camera model with its distortion. Without\n"
    "--seconds or --frames it records until Ctrl-C or the source ends. Ctrl-C stops and keeps what was\n"
    "recorded as a readable scene.\n"
    "  --fault F     injects camera faults for testing: lost:A-B (frames A..B lost), drop:K (frame K dropped),\n"
    "                unpaired:A-B (frames A..B without colour and IR: left out of a recording that has them)\n"
    "  --set k=v     changes a value of a sim scenario (docs/SCENARIOS.md)\n"
    "  --no-pacing   sim and replay sources as fast as they go instead of in real time\n"
    "Exit status 0 done (or stopped by Ctrl-C), 1 the source was lost or a write failed (what was\n"
    "recorded before is kept), 2 bad arguments.\n";

std::atomic<int> g_signal{0};
extern "C" void on_stop_signal(int sig) {
  g_signal.store(sig);
  std::signal(sig, SIG_DFL);  // a second Ctrl-C stops at once
}

// The progress line on stderr: in place on a terminal, every 10 % (or every 100 frames) otherwise.
class RecordProgress {
 public:
  RecordProgress(std::string label, long long frames, double seconds) : label_(std::move(label)), frames_(frames), seconds_(seconds) {}
  void update(long long done, double t_s, long long gaps, bool last) {
    if (last && done == printed_ && !tty_) return;  // the last line is there already
    const double frac = frames_ > 0 ? static_cast<double>(done) / frames_ : seconds_ > 0 ? t_s / seconds_ : -1;
    const int decile = frac >= 0 ? static_cast<int>(10 * frac) : static_cast<int>(done / 100);
    if (!tty_ && decile == last_decile_ && !last) return;
    last_decile_ = decile;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    std::fprintf(stderr, "%srecord %s: %lld frames, %.1f s of source time, %.1f frames/s, %lld gap(s)%s", tty_ ? "\r" : "",
                 label_.c_str(), done, t_s, wall > 0 ? done / wall : 0.0, gaps, tty_ && !last ? "   " : "\n");
    std::fflush(stderr);
    printed_ = done;
  }

 private:
  long long printed_ = -1;
  std::string label_;
  long long frames_;
  double seconds_;
  bool tty_ = isatty(fileno(stderr)) != 0;
  int last_decile_ = -1;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// Removes what a failed write of frame `id` left behind (its image files), so that no image
// without its record is there.
void remove_frame_files(const std::filesystem::path& dir, int id) {
  char name[32];
  std::snprintf(name, sizeof name, "%06d.png", id);
  for (const char* sub : {"depth", "rgb", "ir", "instances", "mask_hand"}) {
    std::error_code ec;
    std::filesystem::remove(dir / sub / name, ec);
  }
}

// After a failed write: complete the scene with the frames before, or mark it unfinished.
std::string keep_what_was_written(std::unique_ptr<BopSceneWriter> writer, const std::filesystem::path& dir, int failed_id) {
  const size_t kept = writer->frames_written();
  remove_frame_files(dir, failed_id);
  std::string why;
  try {
    writer->finish();
    if (kept > 0) {
      (void)BopScene::open(dir);  // the kept frames must read back
      return "kept the " + std::to_string(kept) + " frame(s) before it as a readable scene in " + dir.string();
    }
    why = "no frame was written completely";
  } catch (const std::exception& e) {
    why = std::string("the scene could not be completed: ") + e.what();
  }
  writer.reset();
  std::error_code ec;
  const auto cam = dir / "scene_camera.json";
  if (std::filesystem::exists(cam)) std::filesystem::rename(cam, dir / "scene_camera.json.part", ec);
  return why + "; " + dir.string() + " is left marked unfinished (scene_camera.json.part, no scene_camera.json)";
}

// What a failed write most likely was: the free space where the recording goes.
std::string space_hint(const std::filesystem::path& dir) {
  std::error_code ec;
  const auto sp = std::filesystem::space(dir, ec);
  if (ec) return "";
  char buf[160];
  std::snprintf(buf, sizeof buf, " (%.0f MB free on its disk; a full disk or a file-size limit?)", sp.available / 1e6);
  return buf;
}

}  // namespace

int run_record(const std::vector<std::string>& args) {
  std::string spec, out;
  long long frames = -1;
  double seconds = -1;
  LiveSourceOptions opt;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--out") out = flag_value(args, i);
    else if (a == "--frames") frames = parse_int(flag_value(args, i), "--frames", 1, 100000000);
    else if (a == "--seconds") {
      const std::string v = flag_value(args, i);
      seconds = parse_floats(v, "--seconds", 1)[0];
      if (!(seconds > 0)) throw UsageError("--seconds must be positive, got '" + v + "'");
    } else if (a == "--fault") opt.faults = flag_value(args, i);
    else if (a == "--set") opt.overrides.push_back(flag_value(args, i));
    else if (a == "--no-pacing") opt.real_time = false;
    else if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-') throw UsageError("unknown option " + a + "\n" + kUsage);
    else if (spec.empty()) spec = a;
    else throw UsageError("unexpected argument " + a + "\n" + kUsage);
  }
  if (spec.empty() || out.empty()) throw UsageError(std::string("SOURCE and --out are required\n") + kUsage);
  if (frames > 0 && seconds > 0) throw UsageError("give --seconds or --frames, not both");
  // Ctrl-C is caught before the source opens (a simulator or a camera can take seconds to start):
  // a stop then ends the run before the first frame with a complete, empty scene.
  g_signal = 0;
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  std::signal(SIGXFSZ, SIG_IGN);  // a file-size limit is a failed write (EFBIG), like a full disk
  auto source = open_live_source(spec, opt);
  const std::filesystem::path dir(out);
  auto writer = std::make_unique<BopSceneWriter>(dir, recording_info(*source));
  RecordProgress progress(spec, frames, seconds);
  sensor::SensorFrame f;
  BopFrame bf;
  long long n = 0, gaps = 0;
  double first_t = 0, last_t = 0;
  std::string stopped;  // why the run ended early (empty: done)
  int status = 0;
  while ((frames < 0 || n < frames) && g_signal == 0) {
    bool got = false;
    try {
      got = source->next(f);
    } catch (const sensor::SourceLost& e) {
      stopped = std::string("the camera was lost: ") + e.what();
      status = 1;
      break;
    } catch (const InputError& e) {
      std::fprintf(stderr, "\nflowput record: skipped a frame: %s\n", e.what());
      continue;
    }
    if (!got) {
      const sensor::SourceStatus st = source->status();
      if (st.state == sensor::SourceState::failed) {
        stopped = "the source failed: " + st.reason;
        status = 1;
      }
      break;  // ended: a recording or scenario is over
    }
    if (n == 0) first_t = f.timestamp_s;
    const double t = f.timestamp_s - first_t;
    if (seconds > 0 && t >= seconds) break;
    const double period = 1.0 / source->frame_rate_hz();
    to_bop_frame(f, static_cast<int>(n), bf);
    try {
      writer->write(bf);
    } catch (const std::invalid_argument& e) {
      // A frame the scene cannot hold (checked before anything is written), e.g. one without the
      // colour or IR the first frame had (a live camera's partner frame was dropped): left out.
      std::fprintf(stderr, "\nflowput record: left out a frame at %.3f s: %s\n", t, e.what());
      continue;
    } catch (const InputError& e) {
      std::fprintf(stderr, "\n");
      std::fprintf(stderr, "flowput record: writing frame %lld failed: %s%s\n", n, e.what(), space_hint(dir).c_str());
      std::fprintf(stderr, "flowput record: %s\n", keep_what_was_written(std::move(writer), dir, static_cast<int>(n)).c_str());
      return 1;
    }
    if (n > 0 && t - last_t > 1.5 * period) ++gaps;  // a frame (or more) the camera did not deliver, or left out
    last_t = t;
    ++n;
    progress.update(n, t, gaps, false);
  }
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  progress.update(n, last_t, gaps, true);
  try {
    writer->finish();
  } catch (const InputError& e) {
    std::fprintf(stderr, "flowput record: completing the scene failed: %s\n", e.what());
    std::fprintf(stderr, "flowput record: %s\n", keep_what_was_written(std::move(writer), dir, static_cast<int>(n)).c_str());
    return 1;
  }
  if (g_signal != 0) std::printf("stopped by signal %d: ", g_signal.load());
  if (!stopped.empty()) std::fprintf(stderr, "flowput record: %s\n", stopped.c_str());
  std::printf("recorded %lld frames (%.2f s, %lld gap(s)) of %s to %s%s\n", n, last_t, gaps, spec.c_str(), dir.c_str(),
              status ? " (what was recorded before is kept)" : "");
  return status;
}

FLOWPUT_COMMAND(record, "record", "record SOURCE --out DIR [--seconds S | --frames N]",
                "record a camera (or any source) into a BOP scene, safe against Ctrl-C", 15, run_record);

}  // namespace flowput::cli
