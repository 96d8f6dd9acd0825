// The closed loop in the simulator: the renderer draws through the simulator's true projector,
// the frame lights the simulated scene, and the colour camera sees the light where the object is.
#include <gtest/gtest.h>

#include "gl_fixture.hpp"
#include "sim/simulator.hpp"

namespace flowput::render {
namespace {

const char* kScene =
    "frames: 2\n"
    "table: {size: [1.6, 1.0], base: wood}\n"
    "projector: {brightness: 1.0}\n"
    "objects:\n"
    "  - {name: box, model: box_10x6x3, pose: [0.06, 0.03, 25], color: [110, 110, 110]}\n";

struct Loop {
  sim::Simulator sim;
  BopFrame dark;
  explicit Loop(sim::Scenario sc) : sim(std::move(sc)) {
    sim.set_projector_image(ColorImage(sim.projector_camera().width, sim.projector_camera().height, Rgb8{0, 0, 0}));
    dark = sim.frame(0);
  }
  BopFrame lit_by(const ColorImage& projector_frame) {
    sim.set_projector_image(projector_frame);
    return sim.frame(0);
  }
};

sim::Scenario scenario() {
  sim::Scenario sc = sim::parse_scenario(kScene, "closed_loop_test.yaml");
  sc.camera.noise.enabled = false;
  return sc;
}

// Camera pixels of the box's top face (from the noise-free depth through the true pose).
Image<std::uint8_t> top_mask(const BopFrame& f, const Pose& T_object_camera) {
  Image<std::uint8_t> m(f.depth.width, f.depth.height, 0);
  for (int y = 0; y < f.depth.height; ++y)
    for (int x = 0; x < f.depth.width; ++x) {
      if (f.instances.at(x, y) != sim::kInstanceObject || f.depth.at(x, y) <= 0) continue;
      const Eigen::Vector3f p = T_object_camera * f.camera.unproject(x, y, f.depth.at(x, y)).cast<float>();
      m.at(x, y) = p.z() > 0.0295f;
    }
  return m;
}

bool near_mask(const Image<std::uint8_t>& m, int x, int y, int r) {
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx)
      if (m.contains(x + dx, y + dy) && m.at(x + dx, y + dy)) return true;
  return false;
}

struct Agreement {
  int lit = 0, lit_off_object = 0, top_inner = 0, top_inner_lit = 0;
};

// Lit = the projector raised the pixel's green by more than 40 levels (the box's 110 albedo under
// white light gains ≈ 95; noise is off, so the dark frame differs only by the light).
Agreement agreement(const BopFrame& dark, const BopFrame& lit, const Image<std::uint8_t>& top) {
  Agreement a;
  Image<std::uint8_t> object(dark.instances.width, dark.instances.height, 0);
  for (size_t i = 0; i < object.data.size(); ++i) object.data[i] = dark.instances.data[i] == sim::kInstanceObject;
  for (int y = 0; y < dark.rgb.height; ++y)
    for (int x = 0; x < dark.rgb.width; ++x) {
      const bool is_lit = lit.rgb.at(x, y).g > dark.rgb.at(x, y).g + 40;
      a.lit += is_lit;
      // Off the object by more than one camera pixel (2.6 mm at 0.95 m; the sim looks the
      // projector's light up at the nearest projector pixel, 0.9 mm, so edges are exact to ≈ 1 px).
      a.lit_off_object += is_lit && !near_mask(object, x, y, 1);
      // The top face away from its outline by 2 camera pixels must all be lit.
      bool inner = top.at(x, y);
      for (int d = -2; d <= 2 && inner; ++d) inner = top.contains(x + d, y) && top.at(x + d, y) && top.contains(x, y + d) && top.at(x, y + d);
      a.top_inner += inner;
      a.top_inner_lit += inner && is_lit;
    }
  return a;
}

TEST(ClosedLoop, ProjectedTextureLandsOnTheObjectWhereItsPixelsAre) {
  Loop loop(scenario());
  const sim::SceneState st = loop.sim.state_at(0);
  FLOWPUT_GL_RENDERER(r, loop.sim.projector_camera(), loop.sim.T_table_projector(), RendererConfig{});
  RenderScene s;
  RenderObject o;
  o.mesh = &loop.sim.object_models()[0];
  o.T_table_object = st.T_table_object[0];
  s.objects.push_back(o);
  const BopFrame lit = loop.lit_by(r.render_rgb(s));
  const Pose T_object_camera = st.T_table_object[0].inverse() * loop.sim.T_table_camera();
  const Image<std::uint8_t> top = top_mask(loop.dark, T_object_camera);
  const Agreement a = agreement(loop.dark, lit, top);
  EXPECT_GT(a.top_inner, 300);  // the 10 × 6 cm top covers ≈ 900 camera pixels
  EXPECT_EQ(a.top_inner_lit, a.top_inner);
  EXPECT_EQ(a.lit_off_object, 0);
  EXPECT_GT(a.lit, a.top_inner);

  // The check can fail: the texture drawn 1 cm off lights the table beside the box.
  RenderScene off = s;
  off.objects[0].T_table_object.translation().x() += 0.01f;
  const Agreement b = agreement(loop.dark, loop.lit_by(r.render_rgb(off)), top);
  EXPECT_GT(b.top_inner - b.top_inner_lit, 15) << b.top_inner << " " << b.top_inner_lit;
  EXPECT_GT(b.lit_off_object, 15) << b.lit_off_object;
}

TEST(ClosedLoop, TextureHalvesLandOnTheirHalvesAndTheUserSeesThem) {
  // A texture red on the object's −x half and blue on the +x half: camera pixels of the top whose
  // point (object frame) is more than 4 mm from the midline (one camera pixel and a half) are lit
  // in their half's colour.
  Loop loop(scenario());
  const sim::SceneState st = loop.sim.state_at(0);
  FLOWPUT_GL_RENDERER(r, loop.sim.projector_camera(), loop.sim.T_table_projector(), RendererConfig{});
  const TriangleMesh& box = loop.sim.object_models()[0];
  auto tex = std::make_shared<RgbaImage>(64, 8);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 64; ++x) tex->at(x, y) = x < 32 ? Rgba8{255, 0, 0, 255} : Rgba8{0, 0, 255, 255};
  RenderObject o;
  o.mesh = &box;
  o.T_table_object = st.T_table_object[0];
  o.texture = tex;
  for (const auto& v : box.vertices) o.uv.push_back({(v.x() + 0.05f) / 0.10f, (0.03f - v.y()) / 0.06f});
  RenderScene s;
  s.objects.push_back(o);
  const BopFrame lit = loop.lit_by(r.render_rgb(s));
  const Pose T_object_camera = st.T_table_object[0].inverse() * loop.sim.T_table_camera();
  int judged = 0, right = 0;
  for (int y = 0; y < lit.rgb.height; ++y)
    for (int x = 0; x < lit.rgb.width; ++x) {
      if (lit.instances.at(x, y) != sim::kInstanceObject) continue;
      const Eigen::Vector3f p = T_object_camera * lit.camera.unproject(x, y, lit.depth.at(x, y)).cast<float>();
      if (p.z() < 0.0295f || std::abs(p.x()) < 0.004f || std::abs(p.x()) > 0.046f || std::abs(p.y()) > 0.026f) continue;
      ++judged;
      const Rgb8 a = lit.rgb.at(x, y), d = loop.dark.rgb.at(x, y);
      const bool red = a.r > d.r + 40 && a.b < d.b + 10, blue = a.b > d.b + 40 && a.r < d.r + 10;
      right += p.x() < 0 ? red : blue;
    }
  EXPECT_GT(judged, 300);
  EXPECT_EQ(right, judged);

  // The user's eyes: 0.45 m south of the table's edge, 0.45 m above it, looking at the centre.
  // The lit box top must look red and blue there too (their centres, seen from the user).
  const CameraModel eye = CameraModel::from_fov(320, 200, 60.0 * M_PI / 180);
  const Pose T_table_eye = look_at({0, -0.5f - 0.45f, 0.45f}, {0, 0, 0}, -Eigen::Vector3f::UnitZ());
  const ColorImage view = loop.sim.view(eye, T_table_eye, 0);
  auto seen = [&](float x) {
    const Eigen::Vector3f p = st.T_table_object[0] * Eigen::Vector3f(x, 0, 0.03f);
    const auto uv = eye.project((T_table_eye.inverse() * p).cast<double>());
    return view.at(static_cast<int>(std::lround(uv->x())), static_cast<int>(std::lround(uv->y())));
  };
  const Rgb8 left = seen(-0.025f), right_half = seen(0.025f);
  EXPECT_GT(left.r, left.b + 60);
  EXPECT_GT(right_half.b, right_half.r + 60);
}

TEST(ClosedLoop, SimulatorViewFromTheDepthCameraIsItsColourImage) {
  // Simulator::view (added for the user's-eye view) must shade like frame(): from the depth
  // camera's own pose it gives frame()'s colour image less its sensor noise (σ 1.5 levels): mean
  // absolute difference that of the noise alone, σ·√(2/π) ≈ 1.2 (under 1.5; a shading difference
  // of a few levels anywhere would exceed it), and all but edge pixels (hit differently by the two rasterisations'
  // edge rules: < 1 %) within 8 levels (5σ).
  Loop loop(scenario());
  const sim::SceneState st = loop.sim.state_at(0);
  FLOWPUT_GL_RENDERER(r, loop.sim.projector_camera(), loop.sim.T_table_projector(), RendererConfig{});
  RenderScene s;
  RenderObject o;
  o.mesh = &loop.sim.object_models()[0];
  o.T_table_object = st.T_table_object[0];
  o.colour = {255, 0, 255, 255};
  s.objects.push_back(o);
  const BopFrame lit = loop.lit_by(r.render_rgb(s));
  const ColorImage view = loop.sim.view(loop.sim.depth_camera(), loop.sim.T_table_camera(), 0);
  ASSERT_EQ(view.width, lit.rgb.width);
  double sum = 0;
  int far_off = 0;
  for (size_t i = 0; i < view.data.size(); ++i) {
    const int d = std::abs(view.data[i].r - lit.rgb.data[i].r) + std::abs(view.data[i].g - lit.rgb.data[i].g) +
                  std::abs(view.data[i].b - lit.rgb.data[i].b);
    sum += d / 3.0;
    far_off += d > 24;
  }
  EXPECT_LT(sum / view.data.size(), 1.5);
  EXPECT_LT(far_off, static_cast<int>(view.data.size() / 100));
}

}  // namespace
}  // namespace flowput::render
