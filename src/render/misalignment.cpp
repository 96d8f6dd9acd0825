#include "render/misalignment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace flowput::render {

namespace {
// Möller–Trumbore; returns the ray parameter or +inf. Barycentric bounds get a little slack so
// that a ray through a shared edge (grid samples on a grid mesh) hits one of its triangles.
float ray_triangle(const Eigen::Vector3f& o, const Eigen::Vector3f& d, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                   const Eigen::Vector3f& c) {
  const Eigen::Vector3f e1 = b - a, e2 = c - a;
  const Eigen::Vector3f pv = d.cross(e2);
  const float det = e1.dot(pv);
  if (std::abs(det) < 1e-12f) return std::numeric_limits<float>::infinity();
  const float inv = 1.0f / det;
  const Eigen::Vector3f tv = o - a;
  const float u = tv.dot(pv) * inv;
  if (u < -1e-4f || u > 1 + 1e-4f) return std::numeric_limits<float>::infinity();
  const Eigen::Vector3f qv = tv.cross(e1);
  const float v = d.dot(qv) * inv;
  if (v < -1e-4f || u + v > 1 + 1e-4f) return std::numeric_limits<float>::infinity();
  const float t = e2.dot(qv) * inv;
  return t > 0 ? t : std::numeric_limits<float>::infinity();
}

bool intersect_object(const TriangleMesh& mesh, const Eigen::Vector3f& o, const Eigen::Vector3f& d, Eigen::Vector3f& hit) {
  float best = std::numeric_limits<float>::infinity();
  for (size_t t = 0; t < mesh.num_triangles(); ++t)
    best = std::min(best, ray_triangle(o, d, mesh.vertex(t, 0), mesh.vertex(t, 1), mesh.vertex(t, 2)));
  if (!std::isfinite(best)) return false;
  hit = o + best * d;
  return true;
}
}  // namespace

bool intersect(const TriangleMesh& mesh, const Pose& T, const Eigen::Vector3f& from, const Eigen::Vector3f& dir,
               Eigen::Vector3f& hit_table) {
  const Pose Ti = T.inverse();
  Eigen::Vector3f hit;
  if (!intersect_object(mesh, Ti * from, Ti.linear() * dir, hit)) return false;
  hit_table = T * hit;
  return true;
}

std::vector<Eigen::Vector3f> top_surface_samples(const TriangleMesh& mesh, float spacing_m) {
  std::vector<Eigen::Vector3f> out;
  const Aabb b = mesh.bounds();
  if (!b.valid() || !(spacing_m > 0)) return out;
  for (float y = b.min.y() + spacing_m / 2; y < b.max.y(); y += spacing_m)
    for (float x = b.min.x() + spacing_m / 2; x < b.max.x(); x += spacing_m) {
      Eigen::Vector3f hit;
      if (intersect_object(mesh, {x, y, b.max.z() + 0.01f}, -Eigen::Vector3f::UnitZ(), hit)) out.push_back(hit);
    }
  return out;
}

Misalignment texture_misalignment(const TriangleMesh& mesh, const std::vector<Eigen::Vector3f>& points, const Pose& T_drawn,
                                  const Pose& T_true, const Pose& T_table_projector) {
  const Eigen::Vector3f c = T_table_projector.translation();
  const Pose T_true_inv = T_true.inverse();
  std::vector<double> err;
  Misalignment m;
  for (const Eigen::Vector3f& p : points) {
    const Eigen::Vector3f p_table = T_drawn * p;
    const Eigen::Vector3f dir = (p_table - c).normalized();
    Eigen::Vector3f first;
    // Lit only when p is the first thing its ray meets on the drawn object (1 mm slack).
    if (!intersect(mesh, T_drawn, c, dir, first) || (first - p_table).norm() > 1e-3f) continue;
    ++m.points;
    Eigen::Vector3f q;
    if (!intersect(mesh, T_true, c, dir, q)) {
      ++m.missed;
      continue;
    }
    err.push_back((T_true_inv * q - p).norm());
  }
  if (err.empty()) return m;
  std::sort(err.begin(), err.end());
  m.median_m = err[err.size() / 2];
  m.p95_m = err[std::min(err.size() - 1, static_cast<size_t>(0.95 * err.size()))];
  m.max_m = err.back();
  return m;
}

}  // namespace flowput::render
