#pragma once
// `flowput serve --render TARGET`: a render thread draws the latest state (Runtime::render_scene)
// through the projector model with the renderer (issue 7) and sends each frame to TARGET:
//   out.mp4 (or .avi, .mkv)  a video at `fps` (OpenCV's FFmpeg writer);
//   a directory              frame_000000.png, frame_000001.png, ...;
//   window:NAME              full-screen on the monitor NAME (or index; "window:" = the primary one).
// With a sim: source the frame also becomes the simulated projector's light (the closed loop:
// the colour camera sees it, the IR camera does not).
//
// The renderer's GL context lives on the render thread; the constructor waits for it to exist
// and throws InputError("--render TARGET", why) when it cannot (no EGL, no display, no monitor of
// that name, a video that cannot be opened). Thread safety: construct, stop(), frames() from any thread.
#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "core/camera_model.hpp"
#include "core/pose.hpp"
#include "render/renderer.hpp"

namespace flowput::server {

class Runtime;

struct ProjectorOutputConfig {
  std::string target;            // see above
  double fps = 30;               // frames per second drawn
  std::string backend = "egl";   // for files and directories: "egl" or "egl_device" (headless)
  bool feed_sim = true;          // sim: the frame is the projector's light
  double latency_s = 0.155;      // seconds the renderer predicts objects ahead (§8.1: sensor exposure to light on the table); 0: no prediction
  int nice = 5;                  // niceness of the render thread (0..19): below the frame thread and event delivery (thread_priority.hpp)
};

class ProjectorOutput {
 public:
  ProjectorOutput(Runtime& rt, const CameraModel& projector, const Pose& T_table_projector, ProjectorOutputConfig cfg);
  ~ProjectorOutput();
  ProjectorOutput(const ProjectorOutput&) = delete;
  ProjectorOutput& operator=(const ProjectorOutput&) = delete;
  void stop();
  long frames() const { return frames_; }
  std::string description() const { return description_; }

 private:
  void loop(const CameraModel& projector, const Pose& T_table_projector);
  Runtime& rt_;
  ProjectorOutputConfig cfg_;
  std::atomic<bool> stop_{false};
  std::atomic<long> frames_{0};
  std::string description_;
  std::thread thread_;
};

}  // namespace flowput::server
