#include "perception/table_relative.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace flowput::perception {
namespace {

float height_at(std::span<const float> table_height, int pixel) {
  if (pixel < 0 || static_cast<size_t>(pixel) >= table_height.size())
    throw std::invalid_argument("table_relative: pixel " + std::to_string(pixel) + " outside the table model's " +
                                std::to_string(table_height.size()) + " pixels");
  const float h = table_height[static_cast<size_t>(pixel)];
  return std::isfinite(h) ? h : 0.0f;
}

void shift_cluster(Cluster& c, std::span<const float> table_height) {
  c.bounds_table = Aabb{};
  for (size_t i = 0; i < c.points_table.size(); ++i) {
    if (i < c.pixels.size()) c.points_table[i].z() -= height_at(table_height, c.pixels[i]);
    c.bounds_table.extend(c.points_table[i]);
  }
}

}  // namespace

void points_above_table(PreprocessResult& pre, std::span<const float> table_height) {
  if (table_height.empty()) return;
  for (size_t i = 0; i < pre.above_points_table.size() && i < pre.above_pixels.size(); ++i)
    pre.above_points_table[i].z() -= height_at(table_height, pre.above_pixels[i]);
  for (Cluster& c : pre.clusters)
    if (!c.touches_border) shift_cluster(c, table_height);
}

float table_height_under(const Eigen::Vector3f& p_table, const CameraModel& camera, const Pose& T_camera_table,
                         std::span<const float> table_height) {
  if (table_height.empty()) return 0.0f;
  const Eigen::Vector3f p = T_camera_table * p_table;
  if (!(p.z() > 0)) return 0.0f;
  const auto uv = camera.project(p.cast<double>());
  if (!uv) return 0.0f;
  const long x = std::lround(uv->x()), y = std::lround(uv->y());
  if (x < 0 || y < 0 || x >= camera.width || y >= camera.height) return 0.0f;
  const size_t i = static_cast<size_t>(y) * static_cast<size_t>(camera.width) + static_cast<size_t>(x);
  if (i >= table_height.size()) return 0.0f;
  return std::isfinite(table_height[i]) ? table_height[i] : 0.0f;
}

}  // namespace flowput::perception
