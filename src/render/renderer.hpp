#pragma once
// The projector renderer (OpenGL 3.3 core): draws a RenderScene through the calibrated projector
// model — object textures mapped onto the tracked objects (depth-tested), context layers clipped
// by their contour (stencil), leader lines, UI quads on the table, touch dots — into an offscreen
// frame the size of the projector's image, then shows it (window backend) and/or reads it back.
//
// Lens distortion is exact to the remap's interpolation: with a distorted projector the scene is
// drawn through a wider pinhole and resampled per projector pixel (render/projection.hpp); with
// none it is drawn straight into the projector's image.
//
// Latency (§8.1): objects are drawn at the pose predicted for the moment the frame is shown,
// RenderScene::time_s + latency_s, from their velocity and yaw rate (render/prediction.hpp).
//
// Thread safety: a Renderer owns a GL context, which is current on one thread at a time: use it
// from one thread. Lifetimes: meshes in a RenderScene must live through render(); images are
// shared and kept on the GPU while a scene refers to them.
#include <memory>
#include <string>

#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/pose.hpp"
#include "render/scene.hpp"

namespace flowput::render {

struct RendererConfig {
  // "egl": headless (EGL surfaceless; Mesa's llvmpipe without a GPU). "egl_device": headless on
  // EGL device `egl_device`. "window": full-screen on `monitor` (name or index, "" = primary).
  std::string backend = "egl";
  int egl_device = 0;
  std::string monitor;
  bool predict = true;          // draw objects at their predicted pose
  double latency_s = 0.155;     // seconds from the pose's measurement to the light on the table (§8.1)
  float near_m = 0.05f;         // metres: depth range drawn, from the projector
  float far_m = 10.0f;
  float distortion_supersample = 1.5f;  // resolution of the undistorted pass relative to the projector's
};

class Renderer {
 public:
  struct Created {
    std::unique_ptr<Renderer> renderer;
    std::string error;  // why there is none: what was looked for and what exists
    explicit operator bool() const { return renderer != nullptr; }
  };
  // Never throws for a missing display or GL; returns the reason instead. Throws
  // std::invalid_argument for an unusable projector model.
  static Created create(const CameraModel& projector, const Pose& T_table_projector, RendererConfig cfg = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Draws one frame (and shows it with the window backend).
  void render(const RenderScene& scene);
  // The last frame, top row first: black = no light.
  ColorImage read_rgb() const;
  RgbaImage read_rgba() const;
  ColorImage render_rgb(const RenderScene& scene) {
    render(scene);
    return read_rgb();
  }

  // The pose an object is drawn at for a scene measured at `scene_time_s`.
  Pose drawn_pose(const RenderObject& o) const;
  const CameraModel& projector() const { return projector_; }
  const Pose& T_table_projector() const { return T_table_projector_; }
  const RendererConfig& config() const { return cfg_; }
  // The backend and GL implementation, e.g. "EGL surfaceless: llvmpipe (LLVM 15.0.6, 256 bits), OpenGL 4.5 (Core Profile) Mesa 22.3.6".
  std::string description() const;

 private:
  struct Gl;
  Renderer(const CameraModel& projector, const Pose& T_table_projector, RendererConfig cfg);
  CameraModel projector_;
  Pose T_table_projector_;
  RendererConfig cfg_;
  std::unique_ptr<Gl> gl_;
};

}  // namespace flowput::render
