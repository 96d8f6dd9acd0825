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
  if (foot_full_.rows != p.grid.rows || foot_full_.cols != p.grid.cols) {
    foot_full_ = cv::Mat1b::zeros(p.grid.rows, p.grid.cols);
    foot_box_ = {};
  } else if (foot_box_.area() > 0) {
    foot_full_(foot_box_).setTo(0);
  }
  foot_box_ = {};
  if (footprint_table.size() >= 3) {
    std::vector<cv::Point> pts;
    for (const auto& q : footprint_table) {
      const Eigen::Vector2f c = p.grid.to_cell(q);
      pts.emplace_back(static_cast<int>(std::floor(c.x())), static_cast<int>(std::floor(c.y())));
    }
    cv::fillPoly(foot_full_, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255));
    foot_box_ = cv::boundingRect(pts) & cv::Rect(0, 0, p.grid.cols, p.grid.rows);
  }
  return run(p, foot_full_, foot_box_.area() > 0 ? cv::boundingRect(foot_full_(foot_box_)) + foot_box_.tl() : cv::Rect());
}

const MaxSpaceLayer& MaxSpace::update(const ProjectabilityMap& p, const cv::Mat1b& footprint) {
  const TableGrid& g = p.grid;
  if (p.P.empty()) throw InputError("MaxSpace::update", "the projectability map is empty");
  if (footprint.cols != g.cols || footprint.rows != g.rows)
    throw InputError("MaxSpace::update", "footprint mask is " + std::to_string(footprint.cols) + "x" + std::to_string(footprint.rows) +
                                             ", the grid " + std::to_string(g.cols) + "x" + std::to_string(g.rows));
  return run(p, footprint, cv::boundingRect(footprint));
}

const MaxSpaceLayer& MaxSpace::run(const ProjectabilityMap& p, const cv::Mat1b& footprint, const cv::Rect& fb) {
  const TableGrid& g = p.grid;
  MaxSpaceLayer& L = layer_;
  // Keep the grid-size buffers (a fresh 400k-cell buffer per update costs more in page faults
  // than the rest); clear only what the last update wrote.
  cv::Mat1b region = L.region, clip = L.clip_mask;
  const cv::Rect last_roi = L.roi;
  L = MaxSpaceLayer{};
  if (region.rows != g.rows || region.cols != g.cols) {
    region = cv::Mat1b::zeros(g.rows, g.cols);
    clip = cv::Mat1b::zeros(g.rows, g.cols);
  } else if (last_roi.area() > 0) {
    clip(last_roi).setTo(0);
  }
  L.region = region;
  L.clip_mask = clip;
  // The region's ROI is overwritten below: clear the last one only where the ROI moved.
  auto clear_last_region = [&](const cv::Rect& now) {
    if (last_roi.area() > 0 && last_roi != now && region.size() == cv::Size(g.cols, g.rows)) region(last_roi).setTo(0);
  };
  if (fb.area() == 0) {
    clear_last_region({});
    L.reason = "the footprint has no cell on the grid";
    previous_.release();
    last_proi_ = {};
    return L;
  }
  const int d = std::max(1, cfg_.downsample);
  const int pcols = (g.cols + d - 1) / d, prows = (g.rows + d - 1) / d;
  if (previous_.cols != pcols || previous_.rows != prows) {
    previous_ = cv::Mat1b::zeros(prows, pcols);
    last_proi_ = {};
  }
  // ROI in pooled cells.
  const int reach = static_cast<int>(std::ceil((cfg_.max_reach + cfg_.footprint_margin) / (g.cell * d)));
  const int x0 = std::max(0, fb.x / d - reach), y0 = std::max(0, fb.y / d - reach);
  const int x1 = std::min(pcols, (fb.x + fb.width - 1) / d + 1 + reach), y1 = std::min(prows, (fb.y + fb.height - 1) / d + 1 + reach);
  const cv::Rect proi(x0, y0, x1 - x0, y1 - y0);
  L.roi = cv::Rect(x0 * d, y0 * d, std::min(g.cols, x1 * d) - x0 * d, std::min(g.rows, y1 * d) - y0 * d);
  const int W = proi.width, H = proi.height;
  clear_last_region(L.roi);

  // Max-pool P and the footprint into the ROI (the footprint only over its own box: it is
  // small against the ROI, and zero elsewhere).
  pooled_.create(H, W);
  foot_.create(H, W);
  foot_.setTo(0);
  const bool fast2 = d == 2 && (y0 + H) * 2 <= g.rows && (x0 + W) * 2 <= g.cols;
  if (fast2) {
    // Rows pairwise (cv::max is vectorised), then columns pairwise.
    const cv::Mat even(H, 2 * W, CV_8UC1, const_cast<std::uint8_t*>(p.P.ptr<std::uint8_t>(2 * y0) + 2 * x0), 2 * p.P.step[0]);
    const cv::Mat odd(H, 2 * W, CV_8UC1, const_cast<std::uint8_t*>(p.P.ptr<std::uint8_t>(2 * y0 + 1) + 2 * x0), 2 * p.P.step[0]);
    cv::Mat rowmax = rowmax_;
    cv::max(even, odd, rowmax);
    rowmax_ = rowmax;
    for (int r = 0; r < H; ++r) {
      const std::uint8_t* q = rowmax_.ptr<std::uint8_t>(r);
      std::uint8_t* po = pooled_.ptr<std::uint8_t>(r);
      for (int c = 0; c < W; ++c) po[c] = std::max(q[2 * c], q[2 * c + 1]);
    }
  } else {
    pooled_.setTo(0);
    for (int gr = y0 * d; gr < std::min(g.rows, (y0 + H) * d); ++gr) {
      const std::uint8_t* pr = p.P.ptr<std::uint8_t>(gr);
      std::uint8_t* po = pooled_.ptr<std::uint8_t>(gr / d - y0);
      const int gc_end = std::min(g.cols, (x0 + W) * d);
      for (int pc = 0, gc = x0 * d; gc < gc_end; ++pc)
        for (int k = 0; k < d && gc < gc_end; ++k, ++gc) po[pc] = std::max(po[pc], pr[gc]);
    }
  }
  for (int gr = fb.y; gr < fb.y + fb.height; ++gr) {
    const std::uint8_t* fr = footprint.ptr<std::uint8_t>(gr);
    std::uint8_t* fo = foot_.ptr<std::uint8_t>(gr / d - y0);
    for (int gc = fb.x; gc < fb.x + fb.width; ++gc)
      if (fr[gc]) fo[gc / d - x0] = 255;
  }
  const int m = static_cast<int>(std::lround(cfg_.footprint_margin / (g.cell * d)));
  if (m > 0) cv::dilate(foot_, foot_, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * m + 1, 2 * m + 1)));

  // 1. Free cells, with hysteresis against the previous region (integer thresholds: for a
  // byte v, v < t exactly when v < ceil(t)).
  free_.create(H, W);
  const cv::Mat1b prev = previous_(proi);
  const int t_free = static_cast<int>(std::ceil(cfg_.threshold)), t_keep = static_cast<int>(std::ceil(cfg_.threshold + cfg_.hysteresis));
  for (int r = 0; r < H; ++r) {
    const std::uint8_t *pr = pooled_.ptr<std::uint8_t>(r), *fr = foot_.ptr<std::uint8_t>(r), *hr = prev.ptr<std::uint8_t>(r);
    std::uint8_t* out = free_.ptr<std::uint8_t>(r);
    for (int c = 0; c < W; ++c) {
      const int v = pr[c];
      out[c] = (fr[c] | (v < t_free ? 255 : 0) | (hr[c] && v < t_keep ? 255 : 0)) ? 255 : 0;
    }
  }
  // 2. The connected part touching the footprint, on runs of free cells: runs of adjacent rows
  // that touch (8-connected: overlapping or diagonal) are joined by union-find; the parts with a
  // footprint cell are kept. Work and memory grow with the number of runs, not of cells.
  runs_.clear();
  row_first_.assign(static_cast<size_t>(H) + 1, 0);
  for (int r = 0; r < H; ++r) {
    row_first_[static_cast<size_t>(r)] = static_cast<int>(runs_.size());
    const std::uint8_t* fr = free_.ptr<std::uint8_t>(r);
    for (int c = 0; c < W;) {
      if (!fr[c]) {
        ++c;
        continue;
      }
      const int c0 = c;
      while (c < W && fr[c]) ++c;
      runs_.push_back({r, c0, c, static_cast<int>(runs_.size())});
    }
  }
  row_first_[static_cast<size_t>(H)] = static_cast<int>(runs_.size());
  auto root = [&](int i) {
    while (runs_[static_cast<size_t>(i)].parent != i) {
      runs_[static_cast<size_t>(i)].parent = runs_[static_cast<size_t>(runs_[static_cast<size_t>(i)].parent)].parent;
      i = runs_[static_cast<size_t>(i)].parent;
    }
    return i;
  };
  for (int r = 1; r < H; ++r) {
    int j = row_first_[static_cast<size_t>(r - 1)];
    const int j_end = row_first_[static_cast<size_t>(r)];
    for (int i = row_first_[static_cast<size_t>(r)]; i < row_first_[static_cast<size_t>(r) + 1]; ++i) {
      const Run& a = runs_[static_cast<size_t>(i)];
      while (j < j_end && runs_[static_cast<size_t>(j)].c1 < a.c0) ++j;  // ends before a's diagonal neighbour
      for (int k = j; k < j_end && runs_[static_cast<size_t>(k)].c0 <= a.c1; ++k) {
        const int ra = root(i), rb = root(k);
        if (ra != rb) runs_[static_cast<size_t>(std::max(ra, rb))].parent = std::min(ra, rb);
      }
    }
  }
  keep_.assign(runs_.size(), 0);
  for (size_t i = 0; i < runs_.size(); ++i) {
    const Run& a = runs_[i];
    const std::uint8_t* fr = foot_.ptr<std::uint8_t>(a.r);
    for (int c = a.c0; c < a.c1; ++c)
      if (fr[c]) {
        keep_[static_cast<size_t>(root(static_cast<int>(i)))] = 1;
        break;
      }
  }
  work_.create(H, W);
  work_.setTo(0);
  for (size_t i = 0; i < runs_.size(); ++i)
    if (keep_[static_cast<size_t>(root(static_cast<int>(i)))]) {
      const Run& a = runs_[i];
      std::fill(work_.ptr<std::uint8_t>(a.r) + a.c0, work_.ptr<std::uint8_t>(a.r) + a.c1, std::uint8_t{255});
    }
  // 3. Close tiny holes.
  if (cfg_.close_iterations > 0) {
    const cv::Mat k = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
    cv::dilate(work_, work_, k, cv::Point(-1, -1), cfg_.close_iterations, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::erode(work_, work_, k, cv::Point(-1, -1), cfg_.close_iterations, cv::BORDER_CONSTANT, cv::Scalar(0));
    work_ |= foot_;  // erosion at the ROI's edge must not eat into the footprint
  }
  // Remember, and write the region at grid resolution.
  if (last_proi_.area() > 0 && last_proi_ != proi) previous_(last_proi_ & cv::Rect(0, 0, pcols, prows)).setTo(0);
  work_.copyTo(previous_(proi));
  last_proi_ = proi;
  if (d == 2 && L.roi.width == 2 * W && L.roi.height == 2 * H) {
    cv::Mat1b dst = L.region(L.roi);
    cv::resize(work_, dst, dst.size(), 0, 0, cv::INTER_NEAREST);
  } else
  for (int r = L.roi.y; r < L.roi.y + L.roi.height; ++r) {
    const std::uint8_t* wr = work_.ptr<std::uint8_t>(r / d - y0);
    std::uint8_t* out = L.region.ptr<std::uint8_t>(r) + L.roi.x;
    const int n_out = L.roi.width;
    if (d == 2 && n_out == 2 * W) {
      for (int pc = 0; pc < W; ++pc) out[2 * pc] = out[2 * pc + 1] = wr[pc];
      continue;
    }
    for (int pc = 0, c = 0; pc < W && c < n_out; ++pc)
      for (int k = 0; k < d && c < n_out; ++k, ++c) out[c] = wr[pc];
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
