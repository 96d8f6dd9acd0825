#pragma once
// Where frames come from: one interface over the simulator (live), a recorded BOP scene (replay)
// and a real depth camera (OpenNI2), so the running system (server) does not care which.
//
// A source is `running` while it delivers frames, `ended` when a recording is over (restart()
// plays it again), and `failed` when it cannot deliver (a device unplugged or absent, frames
// stopped), with a reason naming what and where. Frames carry their camera model, and the
// table's pose when the source knows it (the simulator, a recording with flowput_scene.json);
// otherwise the caller fits the table plane itself (perception/table_plane.hpp).
//
// Thread safety: next() and restart() are called from one thread (the capture thread); status()
// may be called from any thread at any time.
#include <cstdint>
#include <optional>
#include <string>

#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/pose.hpp"

namespace flowput::sensor {

enum class SourceState { running, ended, failed };
const char* to_string(SourceState s);

struct SensorFrame {
  std::int64_t index = 0;     // frames delivered since the last (re)start, from 0
  double timestamp_s = 0;     // source time: the recording's or the scenario's clock, from 0 at (re)start
  CameraModel camera;         // intrinsics of depth (and of color and ir, which are registered to it)
  std::optional<Pose> T_table_camera;  // when the source knows where the table is
  DepthImage depth;           // metres, 0 = no measurement
  ColorImage color;           // empty when the source has none
  IrImage ir;                 // empty when the source has none
};

struct SourceStatus {
  SourceState state = SourceState::running;
  std::string reason;         // why ended / failed; empty while running
  std::string last_error;     // the last bad frame (a file that did not decode), kept after recovering
  std::int64_t frames = 0;    // delivered since the last (re)start
  std::int64_t bad_frames = 0;  // frames skipped because they could not be read, since the last (re)start
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;

  // The next frame into `out` (reusing its buffers). Blocks until it is due when the source
  // paces itself in real time. Returns false without touching `out` when the source is not
  // running (see status()). Throws InputError naming the file or device for one frame that
  // cannot be read (a missing or corrupt image): the source stays running, positioned after that
  // frame, and status().last_error says what happened.
  virtual bool next(SensorFrame& out) = 0;
  // From the beginning again (a recording, a scenario), or reopen the device. Throws InputError
  // when that fails (the source is then failed with the same reason).
  virtual void restart() = 0;

  virtual SourceStatus status() const = 0;
  // "sim:toy_car", "replay:/path", "openni2:URI".
  virtual std::string describe() const = 0;
  virtual double frame_rate_hz() const = 0;
};

}  // namespace flowput::sensor
