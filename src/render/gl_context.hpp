#pragma once
// Where the renderer's OpenGL 3.3 core context comes from:
//   egl         headless, EGL's surfaceless platform (Mesa: llvmpipe with no GPU, or the GPU's
//               driver); the frame lives in an FBO only.
//   egl_device  headless on EGL device N (EGL_EXT_platform_device), e.g. one GPU of several.
//   window      a full-screen GLFW window on a chosen monitor (a real projector), when built with
//               GLFW (FLOWPUT_HAVE_GLFW).
// Each factory returns a context or an error that says what it looked for and what exists; none
// throws, so a system without a display keeps running headless. A context belongs to the thread
// that made it current; not thread-safe.
#include <memory>
#include <string>

namespace flowput::render {

class GlContext {
 public:
  virtual ~GlContext() = default;
  virtual void make_current() = 0;
  // Shows the colour attachment of framebuffer `fbo` (w × h, image row r in GL row r) on screen;
  // nothing for headless contexts.
  virtual void present(unsigned fbo, int w, int h) { (void)fbo, (void)w, (void)h; }
  // The window's size for a window context, else 0 × 0.
  virtual int screen_width() const { return 0; }
  virtual int screen_height() const { return 0; }
  // What it is: "EGL surfaceless: Mesa llvmpipe (LLVM 15.0.6, 256 bits), OpenGL 4.5 core".
  virtual std::string description() const = 0;
};

struct ContextResult {
  std::unique_ptr<GlContext> context;
  std::string error;  // set when context is null
};

// `device`: the EGL device index for egl_device (ignored otherwise).
ContextResult create_egl_context(bool use_device, int device);
// `monitor`: a monitor's name (as the system reports it) or its index; "" = the primary one.
ContextResult create_window_context(const std::string& monitor);
// Whether the window backend was built in.
bool window_backend_available();

}  // namespace flowput::render
