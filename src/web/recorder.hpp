#pragma once
// The socket's `record` message (docs/API.md "Web socket"): the frames the server processes, as
// they come, into a BOP recording (io/bop_scene.hpp's BopSceneWriter, the format `flowput record`
// writes and `replay:DIR` plays) under the server's recording folder.
//
// The frame thread only copies the frame into a bounded queue (offer(): only its table pose when
// not recording); a writer thread encodes and writes it. A disk slower than the camera drops frames
// (counted, never waited for); a write that fails ends the recording with the file and the
// reason, keeping the frames before it as a readable scene (BopSceneWriter's rule).
//
// Thread safety: every method may be called from any thread.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "core/pose.hpp"
#include "io/bop_scene.hpp"
#include "sensor/frame_source.hpp"

namespace flowput::server {
class Runtime;
}

namespace flowput::web {

struct RecorderConfig {
  std::filesystem::path dir;       // recordings go to dir/NAME; empty: recording is off (`serve --record-dir`)
  size_t max_queued_frames = 30;   // frames waiting for the disk; beyond, new frames are dropped (counted)
  double max_seconds = 600;        // seconds of source time a recording may take at most (it stops itself)
};

struct RecordingReport {
  bool recording = false;
  std::string name;                // the last recording's
  std::string directory;           // its folder
  std::int64_t frames_written = 0, frames_dropped = 0;
  double seconds = 0;              // source time from its first frame to its last written one
  std::string error;               // why it ended early (a failed write), empty when fine
};

class Recorder {
 public:
  // `base`: the scene's description (scenario, frame rate, projector; the camera is taken from
  // the first frame).
  Recorder(RecorderConfig cfg, BopSceneInfo base);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Starts recording into dir/name. Throws MessageError: FAILED_PRECONDITION when recording is
  // off or one is running, INVALID_ARGUMENT for a name that is not 1..64 of [A-Za-z0-9_.-] (or
  // "." / ".."), ALREADY_EXISTS when dir/name exists. max_seconds > 0 lowers the config's limit.
  RecordingReport start(const std::string& name, double max_seconds);
  // Stops, writes the queued frames and completes the scene; returns the finished report.
  // Not recording: the last report.
  RecordingReport stop();
  RecordingReport report() const;

  // Frame thread: the frame into the queue when recording (a copy), else nothing.
  void offer(const sensor::SensorFrame& f, const Pose& T_table_camera);

 private:
  struct Queued {
    sensor::SensorFrame frame;
    Pose T_table_camera;
  };
  void loop();
  void finish_locked(std::unique_lock<std::mutex>& lock);

  RecorderConfig cfg_;
  BopSceneInfo base_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Queued> queue_;
  std::atomic<bool> active_{false};
  bool stop_requested_ = false, quit_ = false, writer_busy_ = false;
  double limit_s_ = 0, first_t_ = -1;
  std::optional<Pose> last_T_table_camera_;  // the latest frame's (the scene's table)
  RecordingReport report_;
  std::unique_ptr<BopSceneWriter> writer_;
  std::thread thread_;
};

// The scene's description for a recording of this runtime's source: the simulator's (its
// projector, cameras) for a sim: source, else its description and frame rate; the projector of
// ServerConfig::projector when set.
BopSceneInfo recording_info(const server::Runtime& rt);
// {"recording", "name", "directory", "frames_written", "frames_dropped", "seconds", "error"}:
// the reply to `record` (64-bit counts as numbers: they stay far below 2^53).
std::string recording_json(const RecordingReport& r);

}  // namespace flowput::web
