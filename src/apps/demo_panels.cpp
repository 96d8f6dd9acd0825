#include "apps/demo_panels.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>

#include "layout/picture.hpp"
#include "surface/map_image.hpp"

namespace flowput::apps {

namespace {

cv::Mat3b bgr(const ColorImage& img) {
  cv::Mat rgb(img.height, img.width, CV_8UC3, const_cast<Rgb8*>(img.data.data())), out;
  cv::cvtColor(rgb, out, cv::COLOR_RGB2BGR);
  return out;
}

// `img` scaled to fit w × h, centred on black.
cv::Mat3b fit(const cv::Mat3b& img, int w, int h) {
  cv::Mat3b out(h, w, cv::Vec3b(0, 0, 0));
  if (img.empty()) return out;
  const double s = std::min(static_cast<double>(w) / img.cols, static_cast<double>(h) / img.rows);
  cv::Mat r;
  cv::resize(img, r, cv::Size(std::max(1, static_cast<int>(img.cols * s)), std::max(1, static_cast<int>(img.rows * s))), 0, 0,
             s < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  r.copyTo(out(cv::Rect((w - r.cols) / 2, (h - r.rows) / 2, r.cols, r.rows)));
  return out;
}

void caption(cv::Mat3b& img, const std::string& text, double scale = 0.5) {
  int base = 0;
  const cv::Size s = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &base);
  cv::rectangle(img, {0, 0}, {s.width + 12, s.height + 12}, {0, 0, 0}, cv::FILLED);
  cv::putText(img, text, {6, s.height + 5}, cv::FONT_HERSHEY_SIMPLEX, scale, {255, 255, 255}, 1, cv::LINE_AA);
}

std::vector<cv::Point> cells(const surface::TableGrid& g, const std::vector<Eigen::Vector2f>& poly, int ppc) {
  std::vector<cv::Point> pts;
  for (const auto& p : poly) {
    const Eigen::Vector2f c = g.to_cell(p) * static_cast<float>(ppc);
    pts.emplace_back(static_cast<int>(c.x()), static_cast<int>(c.y()));
  }
  return pts;
}

}  // namespace

cv::Mat3b demo_panels(const DemoLoop& loop, const DemoFrame& f, const std::string& text) {
  const CameraModel& eye = loop.eye();
  cv::Mat3b user = f.user_view.empty() ? cv::Mat3b(eye.height, eye.width, cv::Vec3b(60, 60, 60)) : bgr(f.user_view);
  caption(user, text, 0.55);
  const int pw = user.cols / 2, ph = user.rows / 2;

  // Depth (0.75 .. 1.0 m from the camera), invalid black.
  cv::Mat1f depth(f.sensor.depth.height, f.sensor.depth.width, const_cast<float*>(f.sensor.depth.data.data()));
  cv::Mat1b d8;
  depth.convertTo(d8, CV_8U, -255.0 / 0.3, 255.0 * 1.02 / 0.3);
  cv::Mat3b dcol;
  cv::applyColorMap(d8, dcol, cv::COLORMAP_TURBO);
  dcol.setTo(cv::Vec3b(0, 0, 0), depth <= 0);
  cv::Mat3b p_depth = fit(dcol, pw, ph);
  caption(p_depth, "depth camera");

  // Projectability with the context layers' contours and the elements.
  cv::Mat3b heat = surface::heat_map(f.P);
  for (const auto& clip : f.context_clips) cv::polylines(heat, std::vector<std::vector<cv::Point>>{cells(f.grid, clip, 1)}, true, {255, 255, 255}, 1, cv::LINE_AA);
  for (size_t k = 0; k < f.layout.elements.size(); ++k) {
    if (!f.layout.elements[k].visible()) continue;
    const auto c = layout::element_rect(f.elements[k], f.layout.elements[k].pose).corners();
    cv::polylines(heat, std::vector<std::vector<cv::Point>>{cells(f.grid, {c.begin(), c.end()}, 1)}, true, {255, 255, 255}, 1, cv::LINE_AA);
  }
  cv::Mat3b p_proj = fit(heat, pw, ph);
  caption(p_proj, "projectability P (cached) + context contour");

  const layout::CostMap map(f.grid, f.P, f.obstacles);
  layout::PictureOptions po;
  po.pixels_per_cell = 1;
  po.labels = false;
  cv::Mat3b p_layout = fit(layout::draw_layout(map, f.elements, f.layout, po), pw, ph);
  caption(p_layout, "layout: elements, anchors, obstacles");

  cv::Mat3b p_projector = fit(bgr(f.projector), pw, ph);
  caption(p_projector, "projector frame");

  cv::Mat3b top, bottom, right, out;
  cv::hconcat(p_depth, p_proj, top);
  cv::hconcat(p_layout, p_projector, bottom);
  cv::vconcat(top, bottom, right);
  cv::Mat3b r2 = right;
  if (r2.rows != user.rows) r2 = fit(right, right.cols, user.rows);
  cv::hconcat(user, r2, out);
  return out;
}

cv::Mat3b contact_sheet(const std::vector<SheetTile>& tiles, int per_row, int tile_width) {
  if (tiles.empty()) return cv::Mat3b(10, 10, cv::Vec3b(0, 0, 0));
  const int th = tiles[0].image.rows * tile_width / tiles[0].image.cols, cap = 28;
  const int rows = (static_cast<int>(tiles.size()) + per_row - 1) / per_row;
  cv::Mat3b sheet(rows * (th + cap), per_row * tile_width, cv::Vec3b(255, 255, 255));
  for (size_t k = 0; k < tiles.size(); ++k) {
    const int x = static_cast<int>(k) % per_row * tile_width, y = static_cast<int>(k) / per_row * (th + cap);
    fit(tiles[k].image, tile_width, th).copyTo(sheet(cv::Rect(x, y, tile_width, th)));
    cv::putText(sheet, tiles[k].caption, {x + 6, y + th + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0}, 1, cv::LINE_AA);
  }
  return sheet;
}

}  // namespace flowput::apps
