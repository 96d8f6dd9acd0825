#include "surface/map_image.hpp"

#include <algorithm>
#include <cstdio>
#include <opencv2/imgproc.hpp>

namespace flowput::surface {

cv::Mat3b heat_map(const cv::Mat1b& values, const cv::Mat1b& seen) {
  cv::Mat3b out;
  cv::applyColorMap(values, out, cv::COLORMAP_JET);
  if (!seen.empty()) out.setTo(cv::Scalar(128, 128, 128), seen == 0);
  return out;
}

cv::Mat3b color_image(const TableMap& map) {
  cv::Mat3b out;
  cv::cvtColor(map.color, out, cv::COLOR_RGB2BGR);
  out.setTo(cv::Scalar(128, 128, 128), map.seen == 0);
  return out;
}

cv::Mat3b panel_sheet(const std::vector<Panel>& panels, int per_row, int panel_width) {
  if (panels.empty()) return {};
  per_row = std::max(1, std::min(per_row, static_cast<int>(panels.size())));
  const cv::Mat3b& first = panels.front().image;
  const int ph = std::max(1, first.rows * panel_width / std::max(1, first.cols));
  constexpr int kCaption = 26, kGap = 6;
  const int rows = (static_cast<int>(panels.size()) + per_row - 1) / per_row;
  cv::Mat3b sheet(rows * (ph + kCaption + kGap) + kGap, per_row * (panel_width + kGap) + kGap, cv::Vec3b(255, 255, 255));
  for (size_t k = 0; k < panels.size(); ++k) {
    const int r = static_cast<int>(k) / per_row, c = static_cast<int>(k) % per_row;
    const int x = kGap + c * (panel_width + kGap), y = kGap + r * (ph + kCaption + kGap);
    cv::putText(sheet, panels[k].label, {x + 2, y + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::Mat3b scaled;
    cv::resize(panels[k].image, scaled, {panel_width, ph}, 0, 0, cv::INTER_AREA);
    scaled.copyTo(sheet(cv::Rect(x, y + kCaption, panel_width, ph)));
  }
  return sheet;
}

cv::Mat3b projectability_sheet(const TableMap& map, const ProjectabilityMap& p, const ProjectabilityConfig& cfg, int panel_width) {
  char buf[5][64];
  std::snprintf(buf[4], sizeof buf[4], "table map colour (top-down, %.0f mm cells)", map.grid.cell * 1e3);
  std::snprintf(buf[0], sizeof buf[0], "C colour edges (w %.2g)", cfg.w_smooth);
  std::snprintf(buf[1], sizeof buf[1], "L darkness (w %.2g, white %.0f)", cfg.w_light, p.white_level);
  std::snprintf(buf[2], sizeof buf[2], "D depth edges (w %.2g)", cfg.w_depth);
  std::snprintf(buf[3], sizeof buf[3], "U user mask (w %.2g)", cfg.w_user);
  return panel_sheet({{buf[4], color_image(map)},
                      {"P projectability (blue good, red bad)", heat_map(p.P)},
                      {buf[0], heat_map(p.smooth, map.seen)},
                      {buf[1], heat_map(p.light, map.seen)},
                      {buf[2], heat_map(p.depth, map.seen)},
                      {buf[3], heat_map(p.user, map.seen)}},
                     3, panel_width);
}

}  // namespace flowput::surface
