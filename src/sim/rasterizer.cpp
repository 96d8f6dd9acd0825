#include "sim/rasterizer.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/depth_cloud.hpp"

namespace flowput::sim {

RenderCamera::RenderCamera(const CameraModel& m, const Pose& T_world_cam)
    : model(m), T_world_camera(T_world_cam), rays(pixel_rays(m)) {}

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
// Depth buffers hold 0 where nothing has been hit yet, as the finished image does.
constexpr float kNear = 0.05f;  // metres: nothing closer than this to a camera is rendered

void reset(RenderTarget& out, int w, int h, size_t num_meshes) {
  auto fit = [&](auto& img, auto value) {
    if (img.width != w || img.height != h) img = std::decay_t<decltype(img)>(w, h, value);
    else std::fill(img.data.begin(), img.data.end(), value);
  };
  fit(out.depth, 0.0f);
  fit(out.instance, std::uint16_t{0});
  fit(out.surface, std::int32_t{-1});
  fit(out.triangle, std::int32_t{-1});
  fit(out.cos_incidence, 0.0f);
  fit(out.normal_world, Eigen::Vector3f(0, 0, 0));
  fit(out.coverage, std::uint16_t{0});
  out.px_count_all.assign(num_meshes, 0);
  out.bbox_all.assign(num_meshes, {-1, -1, -1, -1});
}

void render_planes(const RenderCamera& cam, const RenderScene& scene, RenderTarget& out) {
  const Eigen::Matrix3f R = cam.T_world_camera.linear();
  const Eigen::Vector3f c = cam.T_world_camera.translation();
  for (size_t k = 0; k < scene.planes.size(); ++k) {
    const RenderPlane& pl = scene.planes[k];
    const Eigen::Vector3f n = pl.T_world_plane.linear().col(2);
    const Eigen::Vector3f ax = pl.T_world_plane.linear().col(0), ay = pl.T_world_plane.linear().col(1);
    const Eigen::Vector3f o = pl.T_world_plane.translation();
    // In camera coordinates the ray is r (z = 1), in the world R r; the hit is c + t R r and its
    // camera depth is t. Solve n·(c + t R r - o) = 0.
    const Eigen::Vector3f n_cam = R.transpose() * n;
    const float num = n.dot(o - c);
    const Eigen::Vector3f ax_cam = R.transpose() * ax, ay_cam = R.transpose() * ay;
    const float ox = ax.dot(c - o), oy = ay.dot(c - o);
    for (size_t i = 0; i < cam.rays.size(); ++i) {
      const Eigen::Vector3f& r = cam.rays[i];
      const float denom = n_cam.dot(r);
      if (std::abs(denom) < 1e-9f) continue;
      const float t = num / denom;
      if (t <= kNear || (out.depth.data[i] > 0 && t >= out.depth.data[i])) continue;
      const float lx = ox + t * ax_cam.dot(r), ly = oy + t * ay_cam.dot(r);
      if (std::abs(lx) > pl.half_x || std::abs(ly) > pl.half_y) continue;
      out.depth.data[i] = t;
      out.instance.data[i] = pl.instance;
      out.surface.data[i] = -2 - static_cast<int>(k);
      out.triangle.data[i] = -1;
    }
  }
}

void render_mesh(const RenderCamera& cam, const RenderMesh& rm, int mesh_index, Image<std::uint16_t>& stamp,
                 RenderTarget& out) {
  const TriangleMesh& mesh = *rm.mesh;
  const Pose T_camera_object = cam.T_world_camera.inverse() * rm.T_world_object;
  const int W = cam.model.width, H = cam.model.height;
  std::vector<Eigen::Vector3f> vc(mesh.vertices.size());
  std::vector<Eigen::Vector2f> uv(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    vc[i] = T_camera_object * mesh.vertices[i];
    if (vc[i].z() > kNear) {
      uv[i] = cam.model.distort_normalized(Eigen::Vector2d(vc[i].x() / vc[i].z(), vc[i].y() / vc[i].z())).cast<float>();
    } else {
      uv[i] = Eigen::Vector2f(kInf, kInf);
    }
  }
  const std::uint16_t my_stamp = static_cast<std::uint16_t>(mesh_index + 1);
  int& count = out.px_count_all[mesh_index];
  int bx0 = W, by0 = H, bx1 = -1, by1 = -1;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    const Eigen::Vector2f &a = uv[tri[0]], &b = uv[tri[1]], &c = uv[tri[2]];
    if (!std::isfinite(a.x()) || !std::isfinite(b.x()) || !std::isfinite(c.x())) continue;
    const Eigen::Vector3f& A = vc[tri[0]];
    const Eigen::Vector3f n = (vc[tri[1]] - A).cross(vc[tri[2]] - A);
    const float d = n.dot(A);  // plane n·p = d in the camera frame
    const bool back = d >= 0;  // the camera (origin) is behind the face
    const float area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    if (std::abs(area) < 1e-12f) continue;
    // The bounding box clamped to the image in float before the cast: a vertex near the camera
    // plane projects to ~1e10 px, beyond int (UBSan: float-cast-overflow).
    const float fx0 = std::max(0.0f, std::ceil(std::min({a.x(), b.x(), c.x()})));
    const float fx1 = std::min(static_cast<float>(W - 1), std::floor(std::max({a.x(), b.x(), c.x()})));
    const float fy0 = std::max(0.0f, std::ceil(std::min({a.y(), b.y(), c.y()})));
    const float fy1 = std::min(static_cast<float>(H - 1), std::floor(std::max({a.y(), b.y(), c.y()})));
    if (!(fx0 <= fx1 && fy0 <= fy1)) continue;
    const int x0 = static_cast<int>(fx0), x1 = static_cast<int>(fx1), y0 = static_cast<int>(fy0), y1 = static_cast<int>(fy1);
    const float s = area > 0 ? 1.0f : -1.0f;
    // Edge functions, normalised to the triangle's orientation; a small negative slack keeps
    // shared edges free of cracks (a pixel on an edge is claimed by both triangles; the z-buffer
    // decides).
    const float slack = -1e-4f * std::abs(area);
    auto edge = [](const Eigen::Vector2f& p, const Eigen::Vector2f& q, float x, float y) {
      return (q.x() - p.x()) * (y - p.y()) - (q.y() - p.y()) * (x - p.x());
    };
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const float fx = static_cast<float>(x), fy = static_cast<float>(y);
        if (s * edge(b, c, fx, fy) < slack || s * edge(c, a, fx, fy) < slack || s * edge(a, b, fx, fy) < slack) continue;
        const size_t i = static_cast<size_t>(y) * W + x;
        if (stamp.data[i] != my_stamp) {
          stamp.data[i] = my_stamp;
          ++count;
          bx0 = std::min(bx0, x), by0 = std::min(by0, y), bx1 = std::max(bx1, x), by1 = std::max(by1, y);
        }
        if (back && rm.cull_back_faces) continue;
        const float denom = n.dot(cam.rays[i]);
        if (std::abs(denom) < 1e-12f) continue;
        const float z = d / denom;
        if (z <= kNear || (out.depth.data[i] > 0 && z >= out.depth.data[i])) continue;
        out.depth.data[i] = z;
        out.instance.data[i] = rm.instance;
        out.surface.data[i] = mesh_index;
        out.triangle.data[i] = static_cast<std::int32_t>(t);
      }
    }
  }
  if (bx1 >= 0) out.bbox_all[mesh_index] = {bx0, by0, bx1 - bx0 + 1, by1 - by0 + 1};
}

void shade_normals(const RenderCamera& cam, const RenderScene& scene, RenderTarget& out) {
  const Eigen::Matrix3f R = cam.T_world_camera.linear();
  for (size_t i = 0; i < out.depth.size(); ++i) {
    const int s = out.surface.data[i];
    if (s == -1 || s == kStaticSurface) continue;
    Eigen::Vector3f n_world;
    if (s <= -2) {
      n_world = scene.planes[static_cast<size_t>(-2 - s)].T_world_plane.linear().col(2);
    } else {
      const RenderMesh& rm = scene.meshes[static_cast<size_t>(s)];
      n_world = (rm.T_world_object.linear() * rm.mesh->face_normal_scaled(static_cast<size_t>(out.triangle.data[i]))).normalized();
    }
    const Eigen::Vector3f ray_world = (R * cam.rays[i]).normalized();
    out.normal_world.data[i] = n_world;
    out.cos_incidence.data[i] = std::abs(n_world.dot(ray_world));
  }
}

}  // namespace

void render_over(const RenderCamera& cam, const RenderTarget& background, const RenderScene& scene, RenderTarget& out) {
  const int W = cam.model.width, H = cam.model.height;
  if (background.depth.width != W || background.depth.height != H)
    throw std::invalid_argument("render_over: the background was rendered for another camera size");
  out.depth.data.assign(background.depth.data.begin(), background.depth.data.end());
  out.depth.width = W, out.depth.height = H;
  out.instance = background.instance;
  out.surface = background.surface;
  out.triangle = background.triangle;
  out.cos_incidence = background.cos_incidence;
  out.normal_world = background.normal_world;
  if (out.coverage.width != W || out.coverage.height != H) out.coverage = Image<std::uint16_t>(W, H, 0);
  else std::fill(out.coverage.data.begin(), out.coverage.data.end(), std::uint16_t{0});
  out.px_count_all.assign(scene.meshes.size(), 0);
  out.bbox_all.assign(scene.meshes.size(), {-1, -1, -1, -1});
  render_planes(cam, scene, out);
  for (size_t m = 0; m < scene.meshes.size(); ++m) render_mesh(cam, scene.meshes[m], static_cast<int>(m), out.coverage, out);
  shade_normals(cam, scene, out);
}

void make_background(RenderTarget& target) {
  for (auto& s : target.surface.data)
    if (s != -1) s = kStaticSurface;
}

void render(const RenderCamera& cam, const RenderScene& scene, RenderTarget& out) {
  const int W = cam.model.width, H = cam.model.height;
  reset(out, W, H, scene.meshes.size());
  render_planes(cam, scene, out);
  for (size_t m = 0; m < scene.meshes.size(); ++m) render_mesh(cam, scene.meshes[m], static_cast<int>(m), out.coverage, out);
  shade_normals(cam, scene, out);
}

}  // namespace flowput::sim
