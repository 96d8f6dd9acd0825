#include "render/renderer.hpp"

#include <gtest/gtest.h>

#include <cstdlib>

#include "gl_fixture.hpp"
#include "sim/shapes.hpp"

namespace flowput::render {
namespace {

const Pose kTableProjector = look_at({0, -0.1f, 2.35f}, {0, 0, 0}, -Eigen::Vector3f::UnitY());

CameraModel plain_projector() { return CameraModel::from_fov(640, 400, 28.0 * M_PI / 180); }
CameraModel distorted_projector() {
  CameraModel c = plain_projector();
  c.cx += 7.25, c.cy -= 5.5;
  c.distortion = {-0.15, 0.06, 0.002, -0.0015, 0.0};
  return c;
}

bool lit(const Rgb8& p) { return p.r > 0 || p.g > 0 || p.b > 0; }

// Even-odd point in polygon.
bool inside(const std::vector<Eigen::Vector2f>& poly, const Eigen::Vector2f& p) {
  bool in = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2f &a = poly[i], &b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) in = !in;
  }
  return in;
}

float distance_to_boundary(const std::vector<Eigen::Vector2f>& poly, const Eigen::Vector2f& p) {
  float best = 1e9f;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2f a = poly[j], d = poly[i] - poly[j];
    const float t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0f, 1.0f);
    best = std::min(best, (a + t * d - p).norm());
  }
  return best;
}

std::vector<Eigen::Vector2f> corners(const RenderQuad& q) {
  const Eigen::Rotation2Df R(q.angle);
  std::vector<Eigen::Vector2f> c;
  for (const Eigen::Vector2f& s : {Eigen::Vector2f(-1, 1), Eigen::Vector2f(-1, -1), Eigen::Vector2f(1, -1), Eigen::Vector2f(1, 1)})
    c.push_back(q.centre + R * s.cwiseProduct(q.size_m / 2));
  return c;
}

struct Mismatch {
  int wrong = 0, checked = 0;
};

// Compares each projector pixel's colour with what should be at the table point its ray hits
// (expected(point) → colour or nullopt for dark). Pixels whose point is within `tol_m` of a
// boundary are not judged.
template <typename F, typename B>
Mismatch compare(const ColorImage& img, const CameraModel& cam, F expected, B boundary_distance, float tol_m) {
  Mismatch m;
  for (int v = 0; v < img.height; ++v)
    for (int u = 0; u < img.width; ++u) {
      const Eigen::Vector2f p = lit_point(cam, kTableProjector, u, v).head<2>();
      if (boundary_distance(p) < tol_m) continue;
      ++m.checked;
      const std::optional<Rgb8> want = expected(p);
      const Rgb8 got = img.at(u, v);
      if (want ? !(got == *want) : lit(got)) ++m.wrong;
    }
  return m;
}

class Quads : public ::testing::TestWithParam<bool> {};

TEST_P(Quads, AppearAtTheirPosesThroughTheProjectorModel) {
  // Ground truth per pixel from core's camera model, independent of GL: the ray of each projector
  // pixel meets the table at a point, which is inside a quad or not. Pixels whose point is more
  // than one pixel footprint (0.95 mm at 640 px over 0.6 m... ≈ 1.9 mm here) from every edge must
  // match exactly; with distortion the remap's bilinear resampling blurs the edge by up to a
  // pixel, so the band is 1.5 footprints there.
  const CameraModel cam = GetParam() ? distorted_projector() : plain_projector();
  RendererConfig cfg;
  FLOWPUT_GL_RENDERER(r, cam, kTableProjector, cfg);
  RenderScene s;
  RenderQuad a;
  a.centre = {-0.15f, 0.10f};
  a.size_m = {0.12f, 0.08f};
  a.angle = 0.5f;
  a.colour = {255, 0, 0, 255};
  RenderQuad b;
  b.centre = {0.2f, -0.12f};
  b.size_m = {0.05f, 0.15f};
  b.angle = -1.2f;
  b.colour = {0, 255, 0, 255};
  s.quads = {a, b};
  const ColorImage img = r.render_rgb(s);
  ASSERT_EQ(img.width, cam.width);
  const auto ca = corners(a), cb = corners(b);
  const float footprint = 2 * 2.35f * std::tan(14.0f * static_cast<float>(M_PI) / 180) / cam.width;
  const Mismatch m = compare(
      img, cam,
      [&](const Eigen::Vector2f& p) -> std::optional<Rgb8> {
        if (inside(cb, p)) return Rgb8{0, 255, 0};
        if (inside(ca, p)) return Rgb8{255, 0, 0};
        return std::nullopt;
      },
      [&](const Eigen::Vector2f& p) { return std::min(distance_to_boundary(ca, p), distance_to_boundary(cb, p)); },
      (GetParam() ? 1.5f : 1.0f) * footprint);
  EXPECT_GT(m.checked, cam.width * cam.height * 9 / 10);
  EXPECT_EQ(m.wrong, 0);
  // And the corners themselves: each projects (core's model, with its distortion) into a pixel
  // whose inward neighbour half a footprint in is the quad's colour.
  for (const auto& c : ca) {
    const Eigen::Vector2f in = c + (a.centre - c).normalized() * 2.5f * footprint;
    const auto uv = cam.project((kTableProjector.inverse() * Eigen::Vector3f(in.x(), in.y(), 0)).cast<double>());
    ASSERT_TRUE(uv);
    EXPECT_EQ(img.at(static_cast<int>(std::lround(uv->x())), static_cast<int>(std::lround(uv->y()))), (Rgb8{255, 0, 0}));
  }
}

INSTANTIATE_TEST_SUITE_P(Render, Quads, ::testing::Values(false, true), [](const auto& i) { return i.param ? "distorted" : "pinhole"; });

class ClippedLayer : public ::testing::TestWithParam<bool> {};

TEST_P(ClippedLayer, NeverSpillsPastItsContour) {
  // A concave star as the contour over a layer rectangle larger than it. Without distortion no
  // lit pixel's ray may meet the table outside the star (the stencil holds pixel centres inside
  // the contour; 0.05 footprints of slack for float rounding on the edge); with distortion, not
  // more than 1.5 footprints outside (the remap's interpolation). Inside, at least that far from
  // the edge, every pixel is lit.
  const CameraModel cam = GetParam() ? distorted_projector() : plain_projector();
  FLOWPUT_GL_RENDERER(r, cam, kTableProjector, RendererConfig{});
  std::vector<Eigen::Vector2f> star;
  for (int k = 0; k < 14; ++k) {
    const float a = 2 * static_cast<float>(M_PI) * k / 14, rad = k % 2 ? 0.07f : 0.2f;
    star.push_back(Eigen::Vector2f(0.03f, -0.02f) + rad * Eigen::Vector2f(std::cos(a), std::sin(a)));
  }
  RenderScene s;
  RenderLayer layer;
  layer.placement.centre = {0.0f, 0.0f};
  layer.placement.size_m = {0.6f, 0.5f};
  layer.placement.colour = {200, 200, 255, 255};
  layer.clip = star;
  s.layers.push_back(layer);
  // A second, unclipped layer elsewhere: the stencil of the first must not clip it.
  RenderLayer free_layer;
  free_layer.placement.centre = {-0.45f, 0.3f};
  free_layer.placement.size_m = {0.1f, 0.1f};
  free_layer.placement.colour = {255, 255, 0, 255};
  s.layers.push_back(free_layer);
  const ColorImage img = r.render_rgb(s);
  const float footprint = 2 * 2.35f * std::tan(14.0f * static_cast<float>(M_PI) / 180) / cam.width;
  const float band = (GetParam() ? 1.5f : 0.05f) * footprint;
  int spilled = 0, lit_inside = 0, inside_deep = 0;
  const auto free_corners = corners(free_layer.placement);
  for (int v = 0; v < img.height; ++v)
    for (int u = 0; u < img.width; ++u) {
      const Eigen::Vector2f p = lit_point(cam, kTableProjector, u, v).head<2>();
      if (inside(free_corners, p) || distance_to_boundary(free_corners, p) < 2 * footprint) continue;
      const bool in = inside(star, p);
      const float d = distance_to_boundary(star, p);
      if (lit(img.at(u, v)) && !in && d > band) ++spilled;
      if (in && d > 1.5f * footprint) {
        ++inside_deep;
        lit_inside += img.at(u, v) == (Rgb8{200, 200, 255});
      }
    }
  EXPECT_EQ(spilled, 0);
  EXPECT_GT(inside_deep, 5000);
  EXPECT_EQ(lit_inside, inside_deep);
  // The unclipped layer is all there.
  const auto uv = cam.project((kTableProjector.inverse() * Eigen::Vector3f(-0.45f, 0.3f, 0)).cast<double>());
  ASSERT_TRUE(uv);
  EXPECT_EQ(img.at(static_cast<int>(std::lround(uv->x())), static_cast<int>(std::lround(uv->y()))), (Rgb8{255, 255, 0}));
}

INSTANTIATE_TEST_SUITE_P(Render, ClippedLayer, ::testing::Values(false, true), [](const auto& i) { return i.param ? "distorted" : "pinhole"; });

TEST(Renderer, ObjectsHideWhatIsUnderThemAndDotsAreOnTop) {
  // A box standing on a quad: the projector's rays that hit the box top show the box's colour,
  // not the quad's (depth test); a dot on the box top shows over everything; a leader line is
  // drawn under its quad.
  const CameraModel cam = plain_projector();
  FLOWPUT_GL_RENDERER(r, cam, kTableProjector, RendererConfig{});
  const TriangleMesh box = sim::box(0.06f, 0.06f, 0.04f);
  RenderScene s;
  RenderObject o;
  o.mesh = &box;
  o.T_table_object = planar_pose(0.0f, 0.0f, 0, 0);
  o.colour = {0, 0, 255, 255};
  s.objects.push_back(o);
  RenderQuad q;
  q.size_m = {0.2f, 0.2f};
  q.colour = {255, 0, 0, 255};
  q.leader = RenderLine{{0.0f, 0.0f, 0.0f}, {0.25f, 0.0f, 0.0f}, 0.01f, {0, 255, 0, 255}};
  s.quads.push_back(q);
  RenderDot d;
  d.p_table = {0.015f, 0.015f, 0.04f};
  d.radius_m = 0.008f;
  d.colour = {255, 255, 255, 255};
  s.dots.push_back(d);
  const ColorImage img = r.render_rgb(s);
  auto at = [&](const Eigen::Vector3f& p) {
    const auto uv = cam.project((kTableProjector.inverse() * p).cast<double>());
    return img.at(static_cast<int>(std::lround(uv->x())), static_cast<int>(std::lround(uv->y())));
  };
  EXPECT_EQ(at({-0.015f, -0.015f, 0.04f}), (Rgb8{0, 0, 255}));  // box top
  EXPECT_EQ(at({0.015f, 0.015f, 0.04f}), (Rgb8{255, 255, 255}));  // the dot
  EXPECT_EQ(at({0.07f, 0.07f, 0.0f}), (Rgb8{255, 0, 0}));        // quad beside the box
  EXPECT_EQ(at({0.07f, 0.0f, 0.0f}), (Rgb8{255, 0, 0}));         // leader under the quad
  EXPECT_EQ(at({0.2f, 0.0f, 0.0f}), (Rgb8{0, 255, 0}));          // leader beyond it
  EXPECT_EQ(at({0.2f, 0.1f, 0.0f}), (Rgb8{0, 0, 0}));            // nothing
}

TEST(Renderer, ObjectsAreDrawnAtTheirPredictedPose) {
  const CameraModel cam = plain_projector();
  RendererConfig cfg;
  cfg.latency_s = 0.2;
  FLOWPUT_GL_RENDERER(r, cam, kTableProjector, cfg);
  const TriangleMesh box = sim::box(0.04f, 0.04f, 0.02f);
  RenderObject o;
  o.mesh = &box;
  o.T_table_object = planar_pose(-0.05f, 0.0f, 0, 0);
  o.velocity = {0.25f, 0, 0};  // 5 cm in 0.2 s
  EXPECT_LT(r.drawn_pose(o).translation().norm(), 1e-6f);
  RenderScene s;
  s.objects.push_back(o);
  const ColorImage img = r.render_rgb(s);
  auto at = [&](const Eigen::Vector3f& p) {
    const auto uv = cam.project((kTableProjector.inverse() * p).cast<double>());
    return img.at(static_cast<int>(std::lround(uv->x())), static_cast<int>(std::lround(uv->y())));
  };
  EXPECT_TRUE(lit(at({0.0f, 0.0f, 0.02f})));
  EXPECT_FALSE(lit(at({-0.05f, 0.0f, 0.0f})));  // where it was measured: dark
}

TEST(Renderer, TexturedObjectShowsItsImageAtItsUvs) {
  // A box top with planar UVs (u along x, v = 0 at +y) and a 2 × 2 texture: each quarter of the
  // top shows its texel's colour (nearest the quarter centres, away from bilinear blending).
  const CameraModel cam = plain_projector();
  FLOWPUT_GL_RENDERER(r, cam, kTableProjector, RendererConfig{});
  const TriangleMesh box = sim::box(0.08f, 0.08f, 0.02f);
  auto tex = std::make_shared<RgbaImage>(2, 2);
  tex->at(0, 0) = {255, 0, 0, 255}, tex->at(1, 0) = {0, 255, 0, 255}, tex->at(0, 1) = {0, 0, 255, 255}, tex->at(1, 1) = {255, 255, 0, 255};
  RenderObject o;
  o.mesh = &box;
  o.T_table_object = planar_pose(0.05f, 0.02f, 0, static_cast<float>(M_PI) / 2);
  o.texture = tex;
  for (const auto& v : box.vertices) o.uv.push_back({(v.x() + 0.04f) / 0.08f, (0.04f - v.y()) / 0.08f});
  RenderScene s;
  s.objects.push_back(o);
  const ColorImage img = r.render_rgb(s);
  auto at = [&](float x, float y) {
    const Eigen::Vector3f p = o.T_table_object * Eigen::Vector3f(x, y, 0.02f);
    const auto uv = cam.project((kTableProjector.inverse() * p).cast<double>());
    return img.at(static_cast<int>(std::lround(uv->x())), static_cast<int>(std::lround(uv->y())));
  };
  // Mipmapped minification blends texels; at the quarter centres the nearest texel dominates.
  auto near = [](Rgb8 a, Rgb8 b) { return std::abs(a.r - b.r) < 60 && std::abs(a.g - b.g) < 60 && std::abs(a.b - b.b) < 60; };
  EXPECT_PRED2(near, at(-0.03f, 0.03f), (Rgb8{255, 0, 0}));
  EXPECT_PRED2(near, at(0.03f, 0.03f), (Rgb8{0, 255, 0}));
  EXPECT_PRED2(near, at(-0.03f, -0.03f), (Rgb8{0, 0, 255}));
  EXPECT_PRED2(near, at(0.03f, -0.03f), (Rgb8{255, 255, 0}));
}

TEST(Renderer, WithoutADisplayCreateSaysWhyAndNothingElseBreaks) {
  if (gl_tests_skipped()) GTEST_SKIP() << "FLOWPUT_SKIP_GL_TESTS=1";
  const CameraModel cam = plain_projector();
  RendererConfig bad_device;
  bad_device.backend = "egl_device";
  bad_device.egl_device = 99;
  const auto a = Renderer::create(cam, kTableProjector, bad_device);
  EXPECT_FALSE(a);
  EXPECT_NE(a.error.find("no EGL device 99"), std::string::npos) << a.error;
  EXPECT_NE(a.error.find("found"), std::string::npos) << a.error;

  // Device 0 exists wherever Mesa is (its software device): the device path works too.
  RendererConfig device0;
  device0.backend = "egl_device";
  const auto dev = Renderer::create(cam, kTableProjector, device0);
  ASSERT_TRUE(dev) << dev.error;
  EXPECT_NE(dev.renderer->description().find("EGL device 0"), std::string::npos);

  RendererConfig unknown;
  unknown.backend = "vulkan";
  const auto b = Renderer::create(cam, kTableProjector, unknown);
  EXPECT_FALSE(b);
  EXPECT_NE(b.error.find("known: egl, egl_device, window"), std::string::npos) << b.error;

  // No X or Wayland: the window backend names what it looked for.
  const char* display = std::getenv("DISPLAY");
  const std::string saved = display ? display : "";
  const char* wl = std::getenv("WAYLAND_DISPLAY");
  const std::string saved_wl = wl ? wl : "";
  unsetenv("DISPLAY");
  unsetenv("WAYLAND_DISPLAY");
  RendererConfig window;
  window.backend = "window";
  window.monitor = "HDMI-1";
  const auto c = Renderer::create(cam, kTableProjector, window);
  if (!saved.empty()) setenv("DISPLAY", saved.c_str(), 1);
  if (!saved_wl.empty()) setenv("WAYLAND_DISPLAY", saved_wl.c_str(), 1);
  EXPECT_FALSE(c);
  EXPECT_TRUE(c.error.find("DISPLAY") != std::string::npos || c.error.find("GLFW") != std::string::npos) << c.error;

  // Headless still works after the failures.
  const auto ok = Renderer::create(cam, kTableProjector, RendererConfig{});
  ASSERT_TRUE(ok) << ok.error;
  EXPECT_NE(ok.renderer->description().find("EGL surfaceless"), std::string::npos);
  const ColorImage img = ok.renderer->render_rgb({});
  EXPECT_EQ(img.width, cam.width);
  // A bad projector model is a programmer's error, not a missing display.
  CameraModel broken = cam;
  broken.fx = 0;
  EXPECT_THROW(Renderer::create(broken, kTableProjector, RendererConfig{}), std::invalid_argument);
}

}  // namespace
}  // namespace flowput::render
