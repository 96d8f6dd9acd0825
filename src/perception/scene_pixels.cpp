#include "perception/scene_pixels.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace flowput::perception {

RayBounds::RayBounds(const std::vector<Eigen::Vector3f>& rays, int width, int height, const Pose& T_table_camera)
    : width_(width), height_(height), T_camera_table_(T_table_camera.inverse()), camera_table_(T_table_camera.translation()) {
  if (width < 0 || height < 0 || rays.size() != static_cast<size_t>(width) * static_cast<size_t>(height))
    throw std::invalid_argument("RayBounds: " + std::to_string(rays.size()) + " rays for a " + std::to_string(width) + "×" +
                                std::to_string(height) + " image");
  constexpr float kInf = std::numeric_limits<float>::infinity();
  const size_t w = static_cast<size_t>(width), h = static_cast<size_t>(height);
  std::vector<float> row_lo(h, kInf), row_hi(h, -kInf), col_lo(w, kInf), col_hi(w, -kInf);
  for (size_t r = 0; r < h; ++r)
    for (size_t c = 0; c < w; ++c) {
      const Eigen::Vector3f& d = rays[r * w + c];
      if (!(d.z() > 0) || !d.allFinite()) continue;  // no point in front of the camera on it
      const float x = d.x() / d.z(), y = d.y() / d.z();
      row_lo[r] = std::min(row_lo[r], y), row_hi[r] = std::max(row_hi[r], y);
      col_lo[c] = std::min(col_lo[c], x), col_hi[c] = std::max(col_hi[c], x);
    }
  // Running maximum from the first row, running minimum from the last: both ascending.
  row_max_y_.resize(h), row_min_y_.resize(h), col_max_x_.resize(w), col_min_x_.resize(w);
  float m = -kInf;
  for (size_t r = 0; r < h; ++r) row_max_y_[r] = m = std::max(m, row_hi[r]);
  m = kInf;
  for (size_t r = h; r-- > 0;) row_min_y_[r] = m = std::min(m, row_lo[r]);
  m = -kInf;
  for (size_t c = 0; c < w; ++c) col_max_x_[c] = m = std::max(m, col_hi[c]);
  m = kInf;
  for (size_t c = w; c-- > 0;) col_min_x_[c] = m = std::min(m, col_lo[c]);
}

PixelRect RayBounds::rect_of_normalised(float x0, float x1, float y0, float y1) const {
  x0 -= kSlack, x1 += kSlack, y0 -= kSlack, y1 += kSlack;
  // A pixel with a ray at y ≥ y0 has row_max_y_ ≥ y0 from its row on; one with y ≤ y1 has
  // row_min_y_ ≤ y1 up to its row. Rows outside [row0, row1] have neither.
  PixelRect r;
  r.row0 = static_cast<int>(std::lower_bound(row_max_y_.begin(), row_max_y_.end(), y0) - row_max_y_.begin());
  r.row1 = static_cast<int>(std::upper_bound(row_min_y_.begin(), row_min_y_.end(), y1) - row_min_y_.begin()) - 1;
  r.col0 = static_cast<int>(std::lower_bound(col_max_x_.begin(), col_max_x_.end(), x0) - col_max_x_.begin());
  r.col1 = static_cast<int>(std::upper_bound(col_min_x_.begin(), col_min_x_.end(), x1) - col_min_x_.begin()) - 1;
  return r;
}

PixelRect RayBounds::rect_of_hull(const Eigen::Vector3f* points_table, int n) const {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  float x0 = kInf, x1 = -kInf, y0 = kInf, y1 = -kInf;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3f p = T_camera_table_ * points_table[i];
    // A corner at or behind the camera plane: the hull's image is unbounded.
    if (!(p.z() > 1e-6f) || !p.allFinite()) return whole();
    const float x = p.x() / p.z(), y = p.y() / p.z();
    x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  }
  if (n <= 0) return {};
  return rect_of_normalised(x0, x1, y0, y1);
}

PixelRect RayBounds::rect_of_cone(const Eigen::Vector3f* directions_table, int n) const {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  float x0 = kInf, x1 = -kInf, y0 = kInf, y1 = -kInf;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3f d = T_camera_table_.linear() * directions_table[i];
    if (!(d.z() > 1e-6f * d.norm()) || !d.allFinite()) return whole();
    const float x = d.x() / d.z(), y = d.y() / d.z();
    x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  }
  if (n <= 0) return {};
  return rect_of_normalised(x0, x1, y0, y1);
}

PixelRect RayBounds::rect_of_box(const Aabb& box_object, const Pose& T_table_object, float margin) const {
  if (!box_object.valid()) return {};
  const Eigen::Vector3f lo = box_object.min.array() - margin, hi = box_object.max.array() + margin;
  Eigen::Vector3f corners[8];
  for (int c = 0; c < 8; ++c) corners[c] = T_table_object * Eigen::Vector3f(c & 1 ? hi.x() : lo.x(), c & 2 ? hi.y() : lo.y(), c & 4 ? hi.z() : lo.z());
  return rect_of_hull(corners, 8);
}

PosedBoxTest::PosedBoxTest(const Aabb& box_object, const Pose& T_table_object, float margin) : box(box_object), valid(box_object.valid()) {
  if (!valid) return;
  // As points_in_box computes them.
  T_object_table = T_table_object.inverse();
  lo = box_object.min.array() - margin, hi = box_object.max.array() + margin;
  for (int c = 0; c < 8; ++c)
    outer.extend(T_table_object * Eigen::Vector3f(c & 1 ? hi.x() : lo.x(), c & 2 ? hi.y() : lo.y(), c & 4 ? hi.z() : lo.z()));
}

void points_in_box(const ScenePixels& scene, const Aabb& box_object, const Pose& T_table_object, float margin,
                   std::vector<Eigen::Vector3f>& out) {
  out.clear();
  const PosedBoxTest box(box_object, T_table_object, margin);
  if (!box.valid || !scene.points) return;
  const std::vector<Eigen::Vector3f>& points = *scene.points;
  if (!scene.usable()) {
    for (const auto& p : points)
      if (box.contains(p)) out.push_back(p);
    return;
  }
  scene.for_each_in(scene.rays->rect_of_box(box_object, T_table_object, margin), [&](size_t i) {
    if (box.contains(points[i])) out.push_back(points[i]);
  });
}

}  // namespace flowput::perception
