// The window backend on a virtual X server (Xvfb), when one is installed: monitor selection by
// name or index with a clear error, a mode that does not fit the projector refused, and a frame
// drawn in the window's GL context (then presented: the blit and swap run without a GL error)
// equal to the headless one. What reaches the screen itself is not read back.
#include <gtest/gtest.h>

#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <spawn.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include "gl_fixture.hpp"
#include "render/gl_context.hpp"

extern char** environ;

namespace flowput::render {
namespace {

const Pose kTableProjector = look_at({0, -0.1f, 2.35f}, {0, 0, 0}, -Eigen::Vector3f::UnitY());

// An Xvfb on a free display number for the test's lifetime; DISPLAY points at it meanwhile.
class VirtualDisplay {
 public:
  explicit VirtualDisplay(const std::string& xvfb, const std::string& screen) {
    for (int n = 91; n < 120 && pid_ == 0; ++n) {
      const std::string sock = "/tmp/.X11-unix/X" + std::to_string(n);
      if (std::filesystem::exists(sock) || std::filesystem::exists("/tmp/.X" + std::to_string(n) + "-lock")) continue;
      display_ = ":" + std::to_string(n);
      std::vector<std::string> args = {xvfb, display_, "-screen", "0", screen, "-nolisten", "tcp", "-noreset"};
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      pid_t pid = 0;
      if (posix_spawn(&pid, xvfb.c_str(), nullptr, nullptr, argv.data(), environ) != 0) return;
      pid_ = pid;
      for (int i = 0; i < 100 && !std::filesystem::exists(sock); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
      ready_ = std::filesystem::exists(sock);
    }
    if (const char* d = std::getenv("DISPLAY")) saved_ = d;
    if (ready_) setenv("DISPLAY", display_.c_str(), 1);
  }
  ~VirtualDisplay() {
    if (saved_.empty()) unsetenv("DISPLAY");
    else setenv("DISPLAY", saved_.c_str(), 1);
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
    }
  }
  bool ready() const { return ready_; }

 private:
  pid_t pid_ = 0;
  bool ready_ = false;
  std::string display_, saved_;
};

TEST(Window, OnAVirtualMonitorShowsWhatHeadlessRenders) {
#ifndef FLOWPUT_XVFB
  GTEST_SKIP() << "Xvfb is not installed (package xvfb): the window backend is not tested here";
#else
  if (gl_tests_skipped()) GTEST_SKIP() << "FLOWPUT_SKIP_GL_TESTS=1";
  const CameraModel cam = CameraModel::from_fov(640, 400, 28.0 * M_PI / 180);
  RendererConfig cfg;
  cfg.backend = "window";
  if (!window_backend_available()) {
    const auto r = Renderer::create(cam, kTableProjector, cfg);
    EXPECT_FALSE(r);
    EXPECT_NE(r.error.find("GLFW"), std::string::npos) << r.error;
    GTEST_SKIP() << "built without GLFW: the window backend says so (" << r.error << ")";
  }
  VirtualDisplay x(FLOWPUT_XVFB, "640x400x24");
  ASSERT_TRUE(x.ready()) << "Xvfb did not start";

  cfg.monitor = "no-such-monitor";
  const auto unknown = Renderer::create(cam, kTableProjector, cfg);
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error.find("no monitor 'no-such-monitor'"), std::string::npos) << unknown.error;
  EXPECT_NE(unknown.error.find("0: '"), std::string::npos) << unknown.error;  // lists what exists

  // The calibration is for the projector's own resolution: a different screen mode is an error.
  cfg.monitor = "0";
  const auto mismatched = Renderer::create(CameraModel::from_fov(1280, 800, 0.5), kTableProjector, cfg);
  ASSERT_FALSE(mismatched);
  EXPECT_NE(mismatched.error.find("640x400"), std::string::npos) << mismatched.error;

  RenderScene s;
  RenderQuad q;
  q.centre = {0.05f, -0.03f};
  q.size_m = {0.2f, 0.1f};
  q.angle = 0.3f;
  q.colour = {255, 128, 0, 255};
  s.quads.push_back(q);
  s.dots.push_back({{-0.2f, 0.1f, 0.0f}, 0.02f, {0, 255, 255, 255}});
  ColorImage on_window;
  {
    const auto w = Renderer::create(cam, kTableProjector, cfg);
    ASSERT_TRUE(w) << w.error;
    EXPECT_NE(w.renderer->description().find("window on monitor"), std::string::npos) << w.renderer->description();
    on_window = w.renderer->render_rgb(s);
  }
  FLOWPUT_GL_RENDERER(headless, cam, kTableProjector, RendererConfig{});
  const ColorImage reference = headless.render_rgb(s);
  // The same GL (llvmpipe) through GLX instead of EGL: the same pixels, a few edge pixels of slack.
  int differ = 0, lit = 0;
  for (size_t i = 0; i < reference.data.size(); ++i) {
    differ += !(reference.data[i] == on_window.data[i]);
    lit += reference.data[i].r > 0 || reference.data[i].g > 0;
  }
  EXPECT_GT(lit, 1000);
  EXPECT_LE(differ, lit / 100);
#endif
}

}  // namespace
}  // namespace flowput::render
