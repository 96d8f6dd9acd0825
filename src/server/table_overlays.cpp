#include "server/table_overlays.hpp"

#include <algorithm>

#include <opencv2/imgproc.hpp>

namespace flowput::server {

std::vector<Eigen::Vector2f> projector_frame_on_table(const CameraModel& projector, const Pose& T_table_projector, int per_edge) {
  std::vector<Eigen::Vector2f> out;
  if (projector.width <= 0 || projector.height <= 0 || per_edge < 1) return out;
  // Pixel centres are at integer coordinates: the image's outer border is half a pixel out.
  const double x0 = -0.5, y0 = -0.5, x1 = projector.width - 0.5, y1 = projector.height - 0.5;
  const Eigen::Vector2d corners[5] = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}, {x0, y0}};
  const Eigen::Vector3d centre = T_table_projector.translation().cast<double>();
  const Eigen::Matrix3d R = T_table_projector.linear().cast<double>();
  for (int e = 0; e < 4; ++e)
    for (int k = 0; k < per_edge; ++k) {
      const Eigen::Vector2d uv = corners[e] + (corners[e + 1] - corners[e]) * (static_cast<double>(k) / per_edge);
      const Eigen::Vector3d dir = R * projector.pixel_ray(uv.x(), uv.y());
      if (dir.z() >= -1e-9) continue;  // parallel to the table or going up: never meets it
      const double t = -centre.z() / dir.z();
      if (t <= 0) continue;  // the table is behind the projector
      const Eigen::Vector3d p = centre + t * dir;
      out.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
    }
  return out;
}

std::vector<Eigen::Vector2f> footprint_hull(const TriangleMesh& mesh, size_t max_vertices) {
  std::vector<Eigen::Vector2f> out;
  if (mesh.vertices.empty()) return out;
  const size_t step = std::max<size_t>(1, mesh.vertices.size() / std::max<size_t>(1, max_vertices));
  std::vector<cv::Point2f> pts;
  for (size_t i = 0; i < mesh.vertices.size(); i += step) pts.emplace_back(mesh.vertices[i].x(), mesh.vertices[i].y());
  std::vector<cv::Point2f> hull;
  cv::convexHull(pts, hull);
  if (hull.size() < 3) return out;
  double area2 = 0;  // twice the signed area, x right / y up: > 0 counter-clockwise
  for (size_t i = 0; i < hull.size(); ++i) {
    const cv::Point2f& a = hull[i];
    const cv::Point2f& b = hull[(i + 1) % hull.size()];
    area2 += static_cast<double>(a.x) * b.y - static_cast<double>(b.x) * a.y;
  }
  if (area2 == 0) return out;
  if (area2 < 0) std::reverse(hull.begin(), hull.end());
  for (const cv::Point2f& p : hull) out.emplace_back(p.x, p.y);
  return out;
}

}  // namespace flowput::server
