#include "surface/max_space.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>

#include "core/error.hpp"

namespace flowput::surface {

std::vector<Eigen::Vector2f> BezierLoop::sample(int steps) const {
  std::vector<Eigen::Vector2f> out;
  const size_t n = points.size() / 3;
  steps = std::max(1, steps);
  out.reserve(n * static_cast<size_t>(steps));
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector2f &p0 = points[3 * k], &a = points[3 * k + 1], &b = points[3 * k + 2], &p1 = points[(3 * k + 3) % points.size()];
    for (int s = 0; s < steps; ++s) {
      const float t = static_cast<float>(s) / static_cast<float>(steps), u = 1 - t;
      out.push_back(u * u * u * p0 + 3 * u * u * t * a + 3 * u * t * t * b + t * t * t * p1);
    }
  }
  return out;
}

BezierLoop bezier_through(const std::vector<Eigen::Vector2f>& poly, float smoothness) {
  BezierLoop loop;
  const size_t n = poly.size();
  if (n < 3) return loop;
  loop.points.reserve(3 * n);
  const float s = std::clamp(smoothness, 0.0f, 1.0f);
  auto tangent = [&](size_t i) { return 0.5f * (poly[(i + 1) % n] - poly[(i + n - 1) % n]); };
  for (size_t i = 0; i < n; ++i) {
    const size_t j = (i + 1) % n;
    loop.points.push_back(poly[i]);
    loop.points.push_back(poly[i] + s * tangent(i) / 3.0f);
    loop.points.push_back(poly[j] - s * tangent(j) / 3.0f);
  }
  return loop;
}

const MaxSpaceLayer& MaxSpace::update(const ProjectabilityMap& p, const std::vector<Eigen::Vector2f>& footprint_table) {
  if (p.P.empty()) throw InputError("MaxSpace::update", "the projectability map is empty");
  cv::Mat1b foot = cv::Mat1b::zeros(p.grid.rows, p.grid.cols);
  if (footprint_table.size() >= 3) {
    std::vector<cv::Point> pts;
    for (const auto& q : footprint_table) {
      const Eigen::Vector2f c = p.grid.to_cell(q);
      pts.emplace_back(static_cast<int>(std::floor(c.x())), static_cast<int>(std::floor(c.y())));
    }
    cv::fillPoly(foot, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255));
  }
  return update(p, foot);
}

const MaxSpaceLayer& MaxSpace::update(const ProjectabilityMap& p, const cv::Mat1b& footprint) {
  const TableGrid& g = p.grid;
  if (p.P.empty()) throw InputError("MaxSpace::update", "the projectability map is empty");
  if (footprint.cols != g.cols || footprint.rows != g.rows)
    throw InputError("MaxSpace::update", "footprint mask is " + std::to_string(footprint.cols) + "x" + std::to_string(footprint.rows) +
                                             ", the grid " + std::to_string(g.cols) + "x" + std::to_string(g.rows));
  MaxSpaceLayer& L = layer_;
  L = MaxSpaceLayer{};
  L.region = cv::Mat1b::zeros(g.rows, g.cols);
  L.clip_mask = cv::Mat1b::zeros(g.rows, g.cols);
  const cv::Rect fb = cv::boundingRect(footprint);
  if (fb.area() == 0) {
    L.reason = "the footprint has no cell on the grid";
    previous_.release();
    return L;
  }
  const int d = std::max(1, cfg_.downsample);
  const int pcols = (g.cols + d - 1) / d, prows = (g.rows + d - 1) / d;
  if (previous_.cols != pcols || previous_.rows != prows) previous_ = cv::Mat1b::zeros(prows, pcols);
  // ROI in pooled cells.
  const int reach = static_cast<int>(std::ceil((cfg_.max_reach + cfg_.footprint_margin) / (g.cell * d)));
  const int x0 = std::max(0, fb.x / d - reach), y0 = std::max(0, fb.y / d - reach);
  const int x1 = std::min(pcols, (fb.x + fb.width - 1) / d + 1 + reach), y1 = std::min(prows, (fb.y + fb.height - 1) / d + 1 + reach);
  const cv::Rect proi(x0, y0, x1 - x0, y1 - y0);
  L.roi = cv::Rect(x0 * d, y0 * d, std::min(g.cols, x1 * d) - x0 * d, std::min(g.rows, y1 * d) - y0 * d);
  const int W = proi.width, H = proi.height;

  // Max-pool P and the footprint into the ROI.
  pooled_.create(H, W);
  foot_.create(H, W);
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      std::uint8_t best = 0, f = 0;
      const int gr0 = (y0 + r) * d, gc0 = (x0 + c) * d;
      for (int rr = gr0; rr < std::min(g.rows, gr0 + d); ++rr) {
        const std::uint8_t* pr = p.P.ptr<std::uint8_t>(rr);
        const std::uint8_t* fr = footprint.ptr<std::uint8_t>(rr);
        for (int cc = gc0; cc < std::min(g.cols, gc0 + d); ++cc) best = std::max(best, pr[cc]), f = std::max(f, fr[cc]);
      }
      pooled_(r, c) = best;
      foot_(r, c) = f;
    }
  const int m = static_cast<int>(std::lround(cfg_.footprint_margin / (g.cell * d)));
  if (m > 0) cv::dilate(foot_, foot_, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * m + 1, 2 * m + 1)));

  // 1. Free cells, with hysteresis against the previous region.
  free_.create(H, W);
  const cv::Mat1b prev = previous_(proi);
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      const float v = pooled_(r, c);
      free_(r, c) = foot_(r, c) || v < cfg_.threshold || (prev(r, c) && v < cfg_.threshold + cfg_.hysteresis) ? 255 : 0;
    }
  // 2. The connected part touching the footprint.
  const int n = cv::connectedComponents(free_, labels_, 8, CV_32S);
  std::vector<std::uint8_t> keep(static_cast<size_t>(n), 0);
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c)
      if (foot_(r, c)) keep[static_cast<size_t>(labels_(r, c))] = 1;
  keep[0] = 0;
  work_.create(H, W);
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) work_(r, c) = keep[static_cast<size_t>(labels_(r, c))] ? 255 : 0;
  // 3. Close tiny holes.
  if (cfg_.close_iterations > 0) {
    const cv::Mat k = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
    cv::dilate(work_, work_, k, cv::Point(-1, -1), cfg_.close_iterations, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::erode(work_, work_, k, cv::Point(-1, -1), cfg_.close_iterations, cv::BORDER_CONSTANT, cv::Scalar(0));
    work_ |= foot_;  // erosion at the ROI's edge must not eat into the footprint
  }
  // Remember, and write the region at grid resolution.
  previous_.setTo(0);
  work_.copyTo(previous_(proi));
  for (int r = L.roi.y; r < L.roi.y + L.roi.height; ++r) {
    const std::uint8_t* wr = work_.ptr<std::uint8_t>(r / d - y0);
    std::uint8_t* out = L.region.ptr<std::uint8_t>(r);
    for (int c = L.roi.x; c < L.roi.x + L.roi.width; ++c) out[c] = wr[c / d - x0];
  }

  // 4. Contours → low-complexity polygons (table metres).
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(work_, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_SIMPLE);
  const double eps = cfg_.polygon_epsilon / (g.cell * d);
  const double min_hole = cfg_.min_hole_area / (g.cell * d * g.cell * d);
  const float cell_d = g.cell * static_cast<float>(d);
  std::vector<std::vector<cv::Point>> raster_outer, raster_holes;
  for (size_t k = 0; k < contours.size(); ++k) {
    const bool hole = hierarchy[k][3] >= 0;
    if (hole && std::abs(cv::contourArea(contours[k])) < min_hole) continue;
    std::vector<cv::Point> poly;
    cv::approxPolyDP(contours[k], poly, eps, true);
    if (poly.size() < 3) continue;
    std::vector<Eigen::Vector2f> pts;
    pts.reserve(poly.size());
    for (const auto& q : poly)
      pts.emplace_back(g.x_min + (static_cast<float>(x0 + q.x) + 0.5f) * cell_d, g.y_max() - (static_cast<float>(y0 + q.y) + 0.5f) * cell_d);
    // 5. Bézier curve through the polygon.
    BezierLoop loop = bezier_through(pts, cfg_.smoothness);
    loop.hole = hole;
    std::vector<cv::Point> raster;
    for (const auto& q : loop.sample(8)) {
      const Eigen::Vector2f c = g.to_cell(q);
      raster.emplace_back(static_cast<int>(std::lround(c.x() - 0.5f)), static_cast<int>(std::lround(c.y() - 0.5f)));
    }
    (hole ? raster_holes : raster_outer).push_back(std::move(raster));
    L.polygons.push_back(std::move(pts));
    L.outline.push_back(std::move(loop));
  }
  // 6. Clip mask: the outline rasterised, within the region.
  if (!raster_outer.empty()) {
    cv::Mat1b roi_mask = L.clip_mask(L.roi);
    const cv::Point shift(-L.roi.x, -L.roi.y);
    cv::fillPoly(roi_mask, raster_outer, cv::Scalar(255), cv::LINE_8, 0, shift);
    if (!raster_holes.empty()) cv::fillPoly(roi_mask, raster_holes, cv::Scalar(0), cv::LINE_8, 0, shift);
    cv::bitwise_and(roi_mask, L.region(L.roi), roi_mask);
  }
  L.area_m2 = cv::countNonZero(L.clip_mask(L.roi)) * static_cast<double>(g.cell) * g.cell;
  L.ok = !L.outline.empty();
  if (!L.ok) L.reason = "no free surface around the footprint";
  return L;
}

MaxSpaceLayer compute_max_space(const ProjectabilityMap& p, const std::vector<Eigen::Vector2f>& footprint_table, const MaxSpaceConfig& cfg) {
  MaxSpace m(cfg);
  return m.update(p, footprint_table);
}

}  // namespace flowput::surface
