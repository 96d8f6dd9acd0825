#include "perception/table_relative.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace flowput::perception {
namespace {

void shift_cluster(Cluster& c, const TableUnder& table) {
  c.bounds_table = Aabb{};
  for (size_t i = 0; i < c.points_table.size(); ++i) {
    if (i < c.pixels.size()) c.points_table[i].z() -= table.at(c.pixels[i]);
    c.bounds_table.extend(c.points_table[i]);
  }
}

}  // namespace

float beyond_error(float h, float error) {
  const float e = std::max(error, 0.0f);
  if (h > e) return h - e;
  if (h < -e) return h + e;
  return 0.0f;
}

float TableUnder::at(int pixel) const {
  if (pixel < 0 || static_cast<size_t>(pixel) >= heights.size())
    throw std::invalid_argument("table_relative: pixel " + std::to_string(pixel) + " outside the table model's " +
                                std::to_string(heights.size()) + " pixels");
  const size_t i = static_cast<size_t>(pixel);
  const float h = heights[i];
  if (!std::isfinite(h)) return 0.0f;
  if (!model || i >= static_cast<size_t>(model->camera().width) * static_cast<size_t>(model->camera().height)) return h;
  // The standard error of the model's height: a learned pixel's mean over the learning frames, a
  // filled-in pixel's fill σ as it stands.
  const float sigma = model->sigma(i);
  const float error = model->learned(i) ? sigma / std::sqrt(static_cast<float>(std::max(model->config().learn_frames, 1))) : sigma;
  return beyond_error(h, error);
}

void points_above_table(PreprocessResult& pre, const TableUnder& table) {
  if (table.empty()) return;
  for (size_t i = 0; i < pre.above_points_table.size() && i < pre.above_pixels.size(); ++i)
    pre.above_points_table[i].z() -= table.at(pre.above_pixels[i]);
  for (Cluster& c : pre.clusters)
    if (!c.touches_border) shift_cluster(c, table);
}

float table_height_under(const Eigen::Vector3f& p_table, const CameraModel& camera, const Pose& T_camera_table, const TableUnder& table) {
  if (table.empty()) return 0.0f;
  const Eigen::Vector3f p = T_camera_table * p_table;
  if (!(p.z() > 0)) return 0.0f;
  const auto uv = camera.project(p.cast<double>());
  if (!uv) return 0.0f;
  const long x = std::lround(uv->x()), y = std::lround(uv->y());
  if (x < 0 || y < 0 || x >= camera.width || y >= camera.height) return 0.0f;
  const size_t i = static_cast<size_t>(y) * static_cast<size_t>(camera.width) + static_cast<size_t>(x);
  if (i >= table.heights.size()) return 0.0f;
  return table.at(static_cast<int>(i));
}

}  // namespace flowput::perception
