// Time to draw one 1920×1080 projector frame headless (EGL surfaceless; here Mesa's llvmpipe,
// software GL on the CPU) with 3 textured objects — the relief map, the toy car and a box, each
// with a 1024² texture — and 12 elements: 8 image quads with leader lines, 2 layers clipped by a
// 256-point contour, 2 touch dots. The frame is read back (glReadPixels waits for the GPU), so
// the time is what a headless frame costs end to end; with a window the read-back is replaced by
// the swap. Pinhole and distorted projector (the remap pass) separately.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>

#include "render/renderer.hpp"
#include "sim/shapes.hpp"

using namespace flowput;
using namespace flowput::render;

namespace {

render::ImagePtr pattern(int w, int h, int seed) {
  auto img = std::make_shared<RgbaImage>(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img->at(x, y) = {static_cast<std::uint8_t>((x * 7 + seed * 40) & 255), static_cast<std::uint8_t>((y * 5 + seed * 90) & 255),
                       static_cast<std::uint8_t>(((x ^ y) + seed * 20) & 255), 255};
  return img;
}

struct Scene {
  std::vector<TriangleMesh> meshes;
  RenderScene scene;
};

const Scene& bench_scene() {
  static const Scene s = [] {
    Scene sc;
    sc.meshes = {sim::relief_map(), sim::toy_car(), sim::box(0.10f, 0.06f, 0.03f)};
    const Pose poses[] = {planar_pose(0.0f, 0.0f, 0, 0.1f), planar_pose(-0.3f, 0.15f, 0, 1.0f), planar_pose(0.3f, -0.1f, 0, -0.4f)};
    for (size_t k = 0; k < sc.meshes.size(); ++k) {
      RenderObject o;
      o.mesh = &sc.meshes[k];
      o.T_table_object = poses[k];
      o.velocity = {0.1f, 0, 0};
      o.texture = pattern(1024, 1024, static_cast<int>(k));
      const Aabb b = sc.meshes[k].bounds();
      for (const auto& v : sc.meshes[k].vertices) o.uv.push_back({(v.x() - b.min.x()) / b.size().x(), (b.max.y() - v.y()) / b.size().y()});
      sc.scene.objects.push_back(o);
    }
    for (int k = 0; k < 8; ++k) {
      RenderQuad q;
      q.centre = {-0.45f + 0.13f * k, k % 2 ? 0.3f : -0.3f};
      q.size_m = {0.1f, 0.075f};
      q.angle = 0.1f * (k - 4);
      q.image = pattern(256, 192, 10 + k);
      q.leader = RenderLine{{q.centre.x(), q.centre.y(), 0}, {0.0f, 0.0f, 0.048f}, 0.002f, {255, 255, 255, 255}};
      sc.scene.quads.push_back(q);
    }
    for (int k = 0; k < 2; ++k) {
      RenderLayer l;
      l.placement.centre = {k ? 0.35f : -0.35f, 0.0f};
      l.placement.size_m = {0.3f, 0.3f};
      l.placement.image = pattern(512, 512, 30 + k);
      for (int i = 0; i < 256; ++i) {
        const float a = 2 * static_cast<float>(M_PI) * i / 256, r = 0.12f + 0.02f * std::sin(5 * a);
        l.clip.push_back(l.placement.centre + r * Eigen::Vector2f(std::cos(a), std::sin(a)));
      }
      sc.scene.layers.push_back(l);
    }
    sc.scene.dots = {RenderDot{{0.01f, 0.01f, 0.048f}, 0.006f, {255, 255, 255, 255}}, RenderDot{{0.2f, 0.2f, 0.0f}, 0.006f, {255, 0, 0, 255}}};
    return sc;
  }();
  return s;
}

void run(benchmark::State& state, bool distorted) {
  CameraModel cam = CameraModel::from_fov(1920, 1080, 28.0 * M_PI / 180);
  if (distorted) cam.distortion = {-0.08, 0.02, 0.001, -0.001, 0};
  const Pose T = look_at({0, -0.1f, 2.35f}, {0, 0, 0}, -Eigen::Vector3f::UnitY());
  auto created = Renderer::create(cam, T, RendererConfig{});
  if (!created) {
    state.SkipWithError(("no GL context: " + created.error).c_str());
    return;
  }
  Renderer& r = *created.renderer;
  state.SetLabel(r.description());
  const Scene& s = bench_scene();
  r.render(s.scene);  // textures uploaded once, outside the timing
  for (auto _ : state) {
    r.render(s.scene);
    benchmark::DoNotOptimize(r.read_rgba());
  }
  size_t tris = 0;
  for (const auto& m : s.meshes) tris += m.num_triangles();
  state.counters["object_triangles"] = static_cast<double>(tris);
}

void BM_RenderFrame1080p(benchmark::State& state) { run(state, false); }
void BM_RenderFrame1080pDistorted(benchmark::State& state) { run(state, true); }

}  // namespace

BENCHMARK(BM_RenderFrame1080p)->Unit(benchmark::kMillisecond)->MinTime(2.0)->Repetitions(3)->ReportAggregatesOnly(true);
BENCHMARK(BM_RenderFrame1080pDistorted)->Unit(benchmark::kMillisecond)->MinTime(2.0)->Repetitions(3)->ReportAggregatesOnly(true);
BENCHMARK_MAIN();
