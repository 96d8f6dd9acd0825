#include "render/uv.hpp"

namespace flowput::render {

std::vector<Eigen::Vector2f> top_view_uv(const TriangleMesh& mesh) {
  const Aabb b = mesh.bounds();
  const float sx = b.size().x() > 0 ? 1.0f / b.size().x() : 0.0f;
  const float sy = b.size().y() > 0 ? 1.0f / b.size().y() : 0.0f;
  std::vector<Eigen::Vector2f> uv;
  uv.reserve(mesh.vertices.size());
  for (const auto& v : mesh.vertices) uv.emplace_back((v.x() - b.min.x()) * sx, (b.max.y() - v.y()) * sy);
  return uv;
}

}  // namespace flowput::render
