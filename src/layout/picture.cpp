#include "layout/picture.hpp"

#include <opencv2/imgproc.hpp>

#include <cmath>

namespace flowput::layout {

Eigen::Vector2f leader_end(const RotatedRect& r, const Eigen::Vector2f& anchor) {
  const Eigen::Vector2f u(std::cos(r.alpha), std::sin(r.alpha)), v(-u.y(), u.x());
  const Eigen::Vector2f d = anchor - r.centre;
  const float du = std::abs(d.dot(u)), dv = std::abs(d.dot(v));
  float t = 1.0f;
  if (du > 0) t = std::min(t, r.half_w / du);
  if (dv > 0) t = std::min(t, r.half_h / dv);
  return r.centre + t * d;
}

cv::Mat3b draw_layout(const CostMap& map, const std::vector<Element>& elements, const LayoutResult& result,
                      const PictureOptions& o) {
  const surface::TableGrid& g = map.grid();
  const int k = std::max(1, o.pixels_per_cell);
  cv::Mat3b img;
  cv::applyColorMap(map.P(), img, cv::COLORMAP_JET);
  if (k > 1) cv::resize(img, img, cv::Size(), k, k, cv::INTER_NEAREST);
  auto px = [&](const Eigen::Vector2f& p) {
    const Eigen::Vector2f c = g.to_cell(p) * static_cast<float>(k);
    return cv::Point(static_cast<int>(std::lround(c.x() * 16)), static_cast<int>(std::lround(c.y() * 16)));  // 4 fractional bits
  };
  auto outline = [&](const cv::Mat1b& mask, const cv::Scalar& colour, int thickness) {
    if (mask.empty()) return;
    std::vector<std::vector<cv::Point>> contours;
    cv::Mat1b m = mask.clone();
    if (k > 1) cv::resize(m, m, cv::Size(), k, k, cv::INTER_NEAREST);
    cv::findContours(m, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    cv::drawContours(img, contours, -1, colour, thickness, cv::LINE_AA);
  };
  outline(o.outline, cv::Scalar(255, 255, 255), 1);
  outline(map.obstacles(), cv::Scalar(0, 0, 0), 2);
  outline(map.obstacles(), cv::Scalar(255, 255, 255), 1);
  // Elements: translucent grey, black border.
  cv::Mat3b overlay = img.clone();
  for (size_t i = 0; i < elements.size() && i < result.elements.size(); ++i) {
    const PlacedElement& pe = result.elements[i];
    if (!pe.visible()) continue;
    const auto corners = element_rect(elements[i], pe.pose).corners();
    std::vector<cv::Point> poly;
    for (const auto& c : corners) poly.push_back(px(c));
    cv::fillConvexPoly(overlay, poly, cv::Scalar(200, 200, 200), cv::LINE_AA, 4);
  }
  cv::addWeighted(overlay, 0.75, img, 0.25, 0, img);
  for (size_t i = 0; i < elements.size() && i < result.elements.size(); ++i) {
    const PlacedElement& pe = result.elements[i];
    if (!pe.visible()) continue;
    const RotatedRect r = element_rect(elements[i], pe.pose);
    std::vector<cv::Point> poly;
    for (const auto& c : r.corners()) poly.push_back(px(c));
    cv::polylines(img, poly, true, cv::Scalar(40, 40, 40), 1, cv::LINE_AA, 4);
    // Leader line: anchor → the element's border (white under black, so it shows on any colour).
    const cv::Point a = px(elements[i].anchor), b = px(leader_end(r, elements[i].anchor));
    cv::line(img, a, b, cv::Scalar(255, 255, 255), 3, cv::LINE_AA, 4);
    cv::line(img, a, b, cv::Scalar(0, 0, 0), 1, cv::LINE_AA, 4);
    if (o.labels) {
      const Eigen::Vector2f c = g.to_cell(r.centre) * static_cast<float>(k);
      cv::putText(img, pe.id, cv::Point(static_cast<int>(c.x()) - 4 * static_cast<int>(pe.id.size()), static_cast<int>(c.y()) + 4),
                  cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
  }
  for (size_t i = 0; i < elements.size(); ++i) {
    if (i < result.elements.size() && !result.elements[i].visible()) continue;
    cv::circle(img, px(elements[i].anchor), 4 * 16, cv::Scalar(255, 255, 255), -1, cv::LINE_AA, 4);
    cv::circle(img, px(elements[i].anchor), 3 * 16, cv::Scalar(0, 0, 0), -1, cv::LINE_AA, 4);
  }
  return img;
}

}  // namespace flowput::layout
