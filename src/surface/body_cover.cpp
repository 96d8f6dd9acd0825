#include "surface/body_cover.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace flowput::surface {

cv::Mat1b body_cells(const TableGrid& grid, std::span<const Eigen::Vector3f> points_table, const Eigen::Vector3f& camera_table,
                     float margin) {
  if (points_table.empty()) return {};
  cv::Mat1b body(grid.rows, grid.cols, std::uint8_t{0});
  const Eigen::Vector3f& C = camera_table;
  auto mark = [&](const Eigen::Vector2f& q) {
    const Eigen::Vector2f c = grid.to_cell(q);
    const int x = static_cast<int>(std::floor(c.x())), y = static_cast<int>(std::floor(c.y()));
    if (x >= 0 && y >= 0 && x < grid.cols && y < grid.rows) body(y, x) = 255;
  };
  for (const Eigen::Vector3f& p : points_table) {
    mark(p.head<2>());
    // Where the camera's ray through p meets the table (z = 0): the table p hides.
    mark((C + (p - C) * (C.z() / std::max(1e-3f, C.z() - p.z()))).head<2>());
  }
  const int r = std::max(1, static_cast<int>(std::ceil(margin / grid.cell)));
  cv::dilate(body, body, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * r + 1, 2 * r + 1}));
  return body;
}

cv::Mat1b BodyHeldP::apply(const cv::Mat1b& P, const cv::Mat1b& body) {
  cv::Mat1b out = P.clone();
  if (!body.empty() && body.size() == P.size() && !kept_.empty() && kept_.size() == P.size()) kept_.copyTo(out, body);
  kept_ = out.clone();
  return out;
}

}  // namespace flowput::surface
