// A full-screen window on a chosen monitor for a real projector (GLFW), or, built without GLFW,
// a factory that says so.
#include <cstdlib>
#include <string>

#include "render/gl_context.hpp"

#ifdef FLOWPUT_HAVE_GLFW
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#define GL_GLEXT_PROTOTYPES
#include <GL/glcorearb.h>
#endif

namespace flowput::render {

#ifndef FLOWPUT_HAVE_GLFW

bool window_backend_available() { return false; }
ContextResult create_window_context(const std::string&) {
  return {nullptr, "this build has no window output (GLFW was not found at configure time: install libglfw3-dev and re-run cmake)"};
}

#else

bool window_backend_available() { return true; }

namespace {

std::string last_glfw_error() {
  const char* text = nullptr;
  const int code = glfwGetError(&text);
  return code == GLFW_NO_ERROR ? std::string("no detail") : std::string(text ? text : "?");
}

class WindowContext final : public GlContext {
 public:
  WindowContext(GLFWwindow* w, std::string what) : window_(w), what_(std::move(what)) { glfwGetFramebufferSize(w, &width_, &height_); }
  ~WindowContext() override {
    glfwDestroyWindow(window_);
    glfwTerminate();
  }
  void make_current() override { glfwMakeContextCurrent(window_); }
  void present(unsigned fbo, int w, int h) override {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
    glViewport(0, 0, width_, height_);
    glClearColor(0, 0, 0, 1);
    glClear(GL_COLOR_BUFFER_BIT);
    // Image row 0 is GL row 0 in the FBO; on screen it must be the top row.
    glBlitFramebuffer(0, 0, w, h, 0, height_, width_, 0, GL_COLOR_BUFFER_BIT, GL_LINEAR);
    glfwSwapBuffers(window_);
    glfwPollEvents();
  }
  int screen_width() const override { return width_; }
  int screen_height() const override { return height_; }
  std::string description() const override { return what_; }

 private:
  GLFWwindow* window_;
  std::string what_;
  int width_ = 0, height_ = 0;
};

}  // namespace

ContextResult create_window_context(const std::string& monitor) {
  ContextResult r;
  const char* x11 = std::getenv("DISPLAY");
  const char* wayland = std::getenv("WAYLAND_DISPLAY");
  if ((!x11 || !*x11) && (!wayland || !*wayland)) {
    r.error = "no display for a projector window: neither DISPLAY nor WAYLAND_DISPLAY is set (use the headless backend 'egl', or start an X server)";
    return r;
  }
  if (!glfwInit()) {
    r.error = std::string("cannot open the display (DISPLAY=") + (x11 ? x11 : "") + "): " + last_glfw_error();
    return r;
  }
  int count = 0;
  GLFWmonitor** monitors = glfwGetMonitors(&count);
  std::string names;
  for (int i = 0; i < count; ++i) {
    const GLFWvidmode* m = glfwGetVideoMode(monitors[i]);
    names += (names.empty() ? "" : ", ") + std::to_string(i) + ": '" + glfwGetMonitorName(monitors[i]) + "'" +
             (m ? " " + std::to_string(m->width) + "x" + std::to_string(m->height) : "");
  }
  GLFWmonitor* chosen = nullptr;
  if (monitor.empty()) {
    chosen = glfwGetPrimaryMonitor();
  } else {
    for (int i = 0; i < count && !chosen; ++i)
      if (monitor == glfwGetMonitorName(monitors[i])) chosen = monitors[i];
    if (!chosen && monitor.find_first_not_of("0123456789") == std::string::npos) {
      const int i = std::atoi(monitor.c_str());
      if (i < count) chosen = monitors[i];
    }
  }
  if (!chosen) {
    r.error = "no monitor '" + (monitor.empty() ? std::string("(primary)") : monitor) + "': the display has " + std::to_string(count) +
              " monitor(s)" + (names.empty() ? "" : ": " + names);
    glfwTerminate();
    return r;
  }
  const GLFWvidmode* mode = glfwGetVideoMode(chosen);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_RED_BITS, mode->redBits);
  glfwWindowHint(GLFW_GREEN_BITS, mode->greenBits);
  glfwWindowHint(GLFW_BLUE_BITS, mode->blueBits);
  glfwWindowHint(GLFW_REFRESH_RATE, mode->refreshRate);
  glfwWindowHint(GLFW_AUTO_ICONIFY, GLFW_FALSE);
  GLFWwindow* w = glfwCreateWindow(mode->width, mode->height, "FlowPut projector", chosen, nullptr);
  if (!w) {
    r.error = std::string("cannot open a full-screen OpenGL 3.3 core window on monitor '") + glfwGetMonitorName(chosen) + "': " + last_glfw_error();
    glfwTerminate();
    return r;
  }
  glfwMakeContextCurrent(w);
  glfwSwapInterval(1);
  const auto* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  const std::string what = std::string("window on monitor '") + glfwGetMonitorName(chosen) + "' " + std::to_string(mode->width) + "x" +
                           std::to_string(mode->height) + ": " + (renderer ? renderer : "?") + ", OpenGL " + (version ? version : "?");
  r.context = std::make_unique<WindowContext>(w, what);
  return r;
}

#endif

}  // namespace flowput::render
