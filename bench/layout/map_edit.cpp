#include "map_edit.hpp"

#include <algorithm>
#include <cmath>
#include <tuple>
#include <vector>

namespace flowput::layout {

cv::Mat1f move_object(const surface::TableGrid& g, const cv::Mat1f& height, const Eigen::Vector2f& from, const Eigen::Vector2f& to,
                      float radius) {
  cv::Mat1f out = height.clone();
  const Eigen::Vector2f d = g.to_cell(to) - g.to_cell(from);
  const int dc = static_cast<int>(std::lround(d.x())), dr = static_cast<int>(std::lround(d.y()));
  std::vector<std::tuple<int, int, float>> moved;
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c)
      if ((g.centre(c, r) - from).norm() <= radius && height(r, c) > 0.0f) {
        moved.emplace_back(r + dr, c + dc, height(r, c));
        out(r, c) = 0.0f;
      }
  for (const auto& [r, c, h] : moved)
    if (r >= 0 && c >= 0 && r < g.rows && c < g.cols) out(r, c) = std::max(out(r, c), h);
  return out;
}

}  // namespace flowput::layout
