#pragma once
// GL tests need a context: Mesa's llvmpipe through EGL surfaceless is there on every machine with
// the packages of scripts/install-deps, CI included. A missing context is a failure naming the
// reason, not a skip — except when FLOWPUT_SKIP_GL_TESTS=1 says so explicitly.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "render/renderer.hpp"

namespace flowput::render {

inline bool gl_tests_skipped() {
  const char* s = std::getenv("FLOWPUT_SKIP_GL_TESTS");
  return s && std::string(s) == "1";
}

#define FLOWPUT_GL_RENDERER(var, projector, T_table_projector, cfg)                                               \
  if (::flowput::render::gl_tests_skipped()) GTEST_SKIP() << "FLOWPUT_SKIP_GL_TESTS=1: GL tests skipped on request"; \
  auto var##_created = ::flowput::render::Renderer::create(projector, T_table_projector, cfg);                    \
  ASSERT_TRUE(var##_created) << "no headless GL context: " << var##_created.error;                                \
  ::flowput::render::Renderer& var = *var##_created.renderer

// The table point (z = height) that projector pixel (u, v) lights: its ray through the model.
inline Eigen::Vector3f lit_point(const CameraModel& cam, const Pose& T_table_cam, double u, double v, float height = 0) {
  const Eigen::Vector3f r = T_table_cam.linear() * cam.pixel_ray(u, v).cast<float>();
  const Eigen::Vector3f c = T_table_cam.translation();
  return c + r * ((height - c.z()) / r.z());
}

}  // namespace flowput::render
