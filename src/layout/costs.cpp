#include "layout/costs.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "core/angles.hpp"
#include "core/error.hpp"

namespace flowput::layout {

std::array<Eigen::Vector2f, 4> RotatedRect::corners() const {
  const Eigen::Vector2f u(std::cos(alpha), std::sin(alpha)), v(-u.y(), u.x());
  return {centre - half_w * u - half_h * v, centre + half_w * u - half_h * v, centre + half_w * u + half_h * v,
          centre - half_w * u + half_h * v};
}

RotatedRect element_rect(const Element& e, const ElementPose& v, float grow) {
  return {v.centre(), 0.5f * e.width * v.s + grow, 0.5f * e.height * v.s + grow, v.alpha};
}

CostMap::CostMap(const surface::TableGrid& grid, const cv::Mat& P, const cv::Mat& obstacles, const CoverConfig& cover)
    : grid_(grid) {
  if (cover.band_rows < 1) throw InputError("layout map", "CoverConfig::band_rows must be >= 1, got " + std::to_string(cover.band_rows));
  band_rows_ = cover.band_rows;
  band_min_rows_ = cover.band_min_height / grid.cell;
  assign(P, obstacles);
}

void CostMap::assign(const cv::Mat& P, const cv::Mat& obstacles) {
  const surface::TableGrid& grid = grid_;
  if (grid.cols <= 0 || grid.rows <= 0 || !(grid.cell > 0))
    throw InputError("layout map", "grid must have positive cols, rows and cell");
  if (P.type() != CV_8UC1 || P.rows != grid.rows || P.cols != grid.cols)
    throw InputError("layout map", "P must be 8-bit single channel, " + std::to_string(grid.rows) + " rows x " +
                                       std::to_string(grid.cols) + " cols (the grid); got " + std::to_string(P.rows) + " x " +
                                       std::to_string(P.cols) + " of type " + std::to_string(P.type()));
  if (!obstacles.empty() && (obstacles.type() != CV_8UC1 || obstacles.rows != grid.rows || obstacles.cols != grid.cols))
    throw InputError("layout map", "obstacle mask must be empty or 8-bit single channel of the grid's size");
  P_ = P;
  if (obstacles.empty()) {
    if (no_obstacles_.rows != grid.rows || no_obstacles_.cols != grid.cols) no_obstacles_ = cv::Mat1b(grid.rows, grid.cols, std::uint8_t{0});
    obstacles_ = no_obstacles_;
  } else {
    obstacles_ = obstacles;
  }
  // Both integral images in one pass, into buffers kept across assign() calls (a new map every
  // frame would otherwise pay for fresh pages each time).
  int_p_.create(grid.rows + 1, grid.cols + 1);
  int_obs_.create(grid.rows + 1, grid.cols + 1);
  std::fill(int_p_[0], int_p_[0] + grid.cols + 1, 0);
  std::fill(int_obs_[0], int_obs_[0] + grid.cols + 1, 0);
  for (int r = 0; r < grid.rows; ++r) {
    const std::uint8_t* prow = P_[r];
    const std::uint8_t* orow = obstacles_[r];
    const int* ip = int_p_[r];
    const int* io = int_obs_[r];
    int* np = int_p_[r + 1];
    int* no = int_obs_[r + 1];
    int sp = 0, so = 0;
    np[0] = no[0] = 0;
    for (int c = 0; c < grid.cols; ++c) {
      sp += prow[c];
      so += orow[c] != 0;
      np[c + 1] = ip[c + 1] + sp;
      no[c + 1] = io[c + 1] + so;
    }
  }
}

void CostMap::set_hidden(const std::vector<cv::Mat1b>& hidden_per_viewer) {
  int_hidden_.resize(hidden_per_viewer.size());
  for (size_t v = 0; v < hidden_per_viewer.size(); ++v) {
    const cv::Mat1b& m = hidden_per_viewer[v];
    if (m.rows != grid_.rows || m.cols != grid_.cols) {
      int_hidden_.clear();
      throw InputError("layout map", "the hidden-cell mask of viewer " + std::to_string(v) + " must be the grid's size, " +
                                         std::to_string(grid_.rows) + " x " + std::to_string(grid_.cols));
    }
    cv::Mat1i& I = int_hidden_[v];
    I.create(grid_.rows + 1, grid_.cols + 1);
    std::fill(I[0], I[0] + grid_.cols + 1, 0);
    for (int r = 0; r < grid_.rows; ++r) {
      const std::uint8_t* row = m[r];
      const int* prev = I[r];
      int* next = I[r + 1];
      int sum = 0;
      next[0] = 0;
      for (int c = 0; c < grid_.cols; ++c) {
        sum += row[c] != 0;
        next[c + 1] = prev[c + 1] + sum;
      }
    }
  }
}

CostMap CostMap::with_obstacles(const cv::Mat1b& extra) const {
  if (extra.rows != grid_.rows || extra.cols != grid_.cols)
    throw InputError("layout map", "the extra obstacle mask must be the grid's size, " + std::to_string(grid_.rows) + " x " +
                                       std::to_string(grid_.cols));
  CostMap m = *this;
  m.int_p_ = cv::Mat1i();  // fresh buffers: assign() must not write into this map's
  m.int_obs_ = cv::Mat1i();
  m.no_obstacles_ = cv::Mat1b();
  cv::Mat1b obs;
  cv::bitwise_or(obstacles_, extra, obs);
  m.assign(P_, obs);
  return m;
}

const cv::Mat1i* CostMap::integral_hidden(int viewer) const {
  return viewer >= 0 && viewer < static_cast<int>(int_hidden_.size()) ? &int_hidden_[static_cast<size_t>(viewer)] : nullptr;
}

CostMap::BoxSums CostMap::box(int c0, int r0, int c1, int r1, int viewer) const {
  BoxSums b;
  b.cells = static_cast<double>(std::max(0, c1 - c0)) * std::max(0, r1 - r0);
  const int cc0 = std::clamp(c0, 0, grid_.cols), cc1 = std::clamp(c1, 0, grid_.cols);
  const int rr0 = std::clamp(r0, 0, grid_.rows), rr1 = std::clamp(r1, 0, grid_.rows);
  const double inside = static_cast<double>(std::max(0, cc1 - cc0)) * std::max(0, rr1 - rr0);
  b.outside_cells = b.cells - inside;
  if (inside > 0) {
    auto s = [&](const cv::Mat1i& I) { return static_cast<double>(I(rr1, cc1) - I(rr0, cc1) - I(rr1, cc0) + I(rr0, cc0)); };
    b.p_sum = s(int_p_);
    b.obstacle_cells = s(int_obs_);
    if (const cv::Mat1i* hid = integral_hidden(viewer)) b.hidden_cells = s(*hid);
  }
  b.p_sum += 255.0 * b.outside_cells;
  return b;
}

namespace {

// x-interval (cell units) of the slab |(q − c)·a| ≤ h on the horizontal line at offset dy from c.
inline bool slab(double ax, double ay, double h, double dy, double& lo, double& hi) {
  const double t = dy * ay;
  if (std::abs(ax) < 1e-12) {
    if (std::abs(t) > h) return false;
    lo = -1e30;
    hi = 1e30;
    return true;
  }
  double a = (-h - t) / ax, b = (h - t) / ax;
  if (a > b) std::swap(a, b);
  lo = a;
  hi = b;
  return true;
}

}  // namespace

Coverage CostMap::cover(const RotatedRect& rect, int viewer) const { return cover_impl(rect, true, viewer); }
Coverage CostMap::cover_exact(const RotatedRect& rect, int viewer) const { return cover_impl(rect, false, viewer); }

Coverage CostMap::cover_impl(const RotatedRect& rect, bool banding, int viewer) const {
  const cv::Mat1i* hid = integral_hidden(viewer);
  const double cell = grid_.cell;
  const double qcx = (rect.centre.x() - grid_.x_min) / cell, qcy = (grid_.y_max() - rect.centre.y()) / cell;
  const double ca = std::cos(rect.alpha), sa = std::sin(rect.alpha);
  // Axes in cell coordinates (rows grow southwards, so y flips).
  const double ux = ca, uy = -sa, vx = -sa, vy = -ca;
  const double hw = rect.half_w / cell, hh = rect.half_h / cell;
  const double ext_y = hw * std::abs(uy) + hh * std::abs(vy);
  const double ext_x = hw * std::abs(ux) + hh * std::abs(vx);
  // No hidden cell anywhere the sums below read (the rows they take and the columns of the
  // bounding box, a cell wider each side): the hidden share is exactly 0, as summed.
  if (hid && !any_hidden(*hid, qcx, qcy, ext_x, ext_y)) hid = nullptr;
  // Tall rectangles wholly on the map and clear of obstacles: c_P over bands of `band_rows_`
  // rows (see cover_banded). Its bounding box decides, so feasibility is exactly the row-by-row one.
  if (banding && band_rows_ > 1 && 2.0 * ext_y >= band_min_rows_) {
    const int c0 = static_cast<int>(std::floor(qcx - ext_x)), c1 = static_cast<int>(std::floor(qcx + ext_x)) + 1;
    const int r0 = static_cast<int>(std::floor(qcy - ext_y)), r1 = static_cast<int>(std::floor(qcy + ext_y)) + 1;
    if (c0 >= 0 && r0 >= 0 && c1 <= grid_.cols && r1 <= grid_.rows &&
        int_obs_(r1, c1) - int_obs_(r0, c1) - int_obs_(r1, c0) + int_obs_(r0, c0) == 0)
      return cover_banded(qcx, qcy, ux, uy, vx, vy, hw, hh, ext_y, hid);
  }
  return cover_rows(qcx, qcy, ux, uy, vx, vy, hw, hh, ext_y, hid);
}

bool CostMap::any_hidden(const cv::Mat1i& hid, double qcx, double qcy, double ext_x, double ext_y) const {
  int r_lo = static_cast<int>(std::ceil(qcy - ext_y - 0.5)), r_hi = static_cast<int>(std::floor(qcy + ext_y - 0.5));
  if (r_hi < r_lo) r_lo = r_hi = static_cast<int>(std::floor(qcy));  // cover_rows' degenerate row
  const int r0 = std::max(0, r_lo), r1 = std::min(grid_.rows, r_hi + 1);
  const int c0 = std::clamp(static_cast<int>(std::floor(qcx - ext_x - 0.5)) - 1, 0, grid_.cols - 1);
  const int c1 = std::clamp(static_cast<int>(std::floor(qcx + ext_x + 0.5)) + 1, 0, grid_.cols - 1) + 1;
  if (r1 <= r0) return false;
  return hid(r1, c1) - hid(r0, c1) - hid(r1, c0) + hid(r0, c0) != 0;
}

Coverage CostMap::cover_banded(double qcx, double qcy, double ux, double uy, double vx, double vy, double hw, double hh,
                               double ext_y, const cv::Mat1i* hid) const {
  // The same rows as row by row (those whose centre the rectangle's vertical extent reaches),
  // grouped into bands: rows [k m, k m + k) wholly among them form one band, the few left at the
  // ends stay single rows. A band's interval between the rectangle's edges is taken on its middle
  // line (the midpoint rule: exact for the length of a straight edge) and its P between them
  // summed over its k rows at once from the integral image; the partial cells at the interval's
  // ends take their column of k cells linearly, so c_P still moves continuously with x.
  const int k = band_rows_;
  const int r_lo = static_cast<int>(std::ceil(qcy - ext_y - 0.5)), r_hi = static_cast<int>(std::floor(qcy + ext_y - 0.5));
  double p_sum = 0, hidden = 0, len = 0;
  const int cols = grid_.cols;
  for (int r0 = r_lo; r0 <= r_hi;) {
    const int h = (r0 % k == 0 && r0 + k - 1 <= r_hi) ? k : 1;
    const int r1 = r0 + h;
    const double dy = r0 + 0.5 * h - qcy;
    double a0, a1, b0, b1;
    const bool in = slab(ux, uy, hw, dy, a0, a1) && slab(vx, vy, hh, dy, b0, b1);
    const double xl = in ? std::max(0.0, qcx + std::max(a0, b0)) : 0, xr = in ? std::min(static_cast<double>(cols), qcx + std::min(a1, b1)) : 0;
    if (xr > xl) {
      // Between the band's edges along its rows of the integral image I: whole cells, and the
      // partial cell's column of h cells linearly, so the sums move continuously with x.
      auto between = [&](const cv::Mat1i& I) {
        const int* i0 = I[r0];
        const int* i1 = I[r1];
        auto prefix = [&](double x) {
          int c = static_cast<int>(x);
          if (c >= cols) c = cols - 1;
          const int whole = i1[c] - i0[c];
          return whole + (x - c) * (i1[c + 1] - i0[c + 1] - whole);
        };
        return prefix(xr) - prefix(xl);
      };
      p_sum += between(int_p_);
      if (hid) hidden += between(*hid);
      len += h * (xr - xl);
    }
    r0 = r1;
  }
  if (len <= 0) return cover_rows(qcx, qcy, ux, uy, vx, vy, hw, hh, ext_y, hid);
  Coverage c;
  c.area_cells = len;
  c.mean_p = p_sum / len;
  c.hidden_fraction = hidden / len;
  return c;
}

Coverage CostMap::cover_rows(double qcx, double qcy, double ux, double uy, double vx, double vy, double hw, double hh,
                             double ext_y, const cv::Mat1i* hid) const {
  int r_lo = static_cast<int>(std::ceil(qcy - ext_y - 0.5)), r_hi = static_cast<int>(std::floor(qcy + ext_y - 0.5));
  if (r_hi < r_lo) r_lo = r_hi = static_cast<int>(std::floor(qcy));  // thinner than a row: its centre row
  double p_sum = 0, obs = 0, hidden = 0, len = 0, out_len = 0;
  const int cols = grid_.cols;
  for (int r = r_lo; r <= r_hi; ++r) {
    const double dy = r + 0.5 - qcy;
    double a0, a1, b0, b1;
    if (!slab(ux, uy, hw, dy, a0, a1) || !slab(vx, vy, hh, dy, b0, b1)) continue;
    double xl = qcx + std::max(a0, b0), xr = qcx + std::min(a1, b1);
    if (r_lo == r_hi && xr <= xl) {  // degenerate: a point-sized sample at the centre
      xl = qcx - 0.5;
      xr = qcx + 0.5;
    }
    if (xr <= xl) continue;
    len += xr - xl;
    if (r < 0 || r >= grid_.rows) {
      out_len += xr - xl;
      continue;
    }
    const double cl = std::clamp(xl, 0.0, static_cast<double>(cols)), cr = std::clamp(xr, 0.0, static_cast<double>(cols));
    out_len += (xr - xl) - (cr - cl);
    if (cr <= cl) continue;
    const int* ip0 = int_p_[r];
    const int* ip1 = int_p_[r + 1];
    const int* io0 = int_obs_[r];
    const int* io1 = int_obs_[r + 1];
    const std::uint8_t* prow = P_[r];
    const std::uint8_t* orow = obstacles_[r];
    // Continuous prefix along the row: whole cells from the integral image, the partial cell linearly.
    auto prefix = [&](double x, double& fp, double& fo) {
      int k = static_cast<int>(x);
      if (k >= cols) k = cols - 1;
      const double frac = x - k;
      fp = (ip1[k] - ip0[k]) + frac * prow[k];
      fo = (io1[k] - io0[k]) + frac * (orow[k] != 0 ? 1.0 : 0.0);
    };
    double pl, ol, pr, orr;
    prefix(cl, pl, ol);
    prefix(cr, pr, orr);
    p_sum += pr - pl;
    obs += orr - ol;
    if (hid) {  // the same continuous prefix, the partial cell's value read off the integral image
      const int* ih0 = (*hid)[r];
      const int* ih1 = (*hid)[r + 1];
      auto hprefix = [&](double x) {
        int k = static_cast<int>(x);
        if (k >= cols) k = cols - 1;
        const int whole = ih1[k] - ih0[k];
        return whole + (x - k) * (ih1[k + 1] - ih0[k + 1] - whole);
      };
      hidden += hprefix(cr) - hprefix(cl);
    }
  }
  Coverage c;
  c.area_cells = len;
  if (len <= 0) return c;
  c.mean_p = (p_sum + 255.0 * out_len) / len;
  c.obstacle_cells = obs;
  c.outside_fraction = out_len / len;
  c.hidden_fraction = std::min(1.0, hidden / len);
  return c;
}

double normalised_angle_cost(float alpha, float facing) {
  return std::abs(wrap_angle(static_cast<double>(alpha) - facing)) / kPiD;
}

double normalised_scale_cost(const Element& e, float s) {
  const double range = std::max(e.preferred_scale - e.s_min, e.s_max - e.preferred_scale);
  if (range <= 0) return 0;
  return std::min(1.0, std::abs(static_cast<double>(s) - e.preferred_scale) / range);
}

Eigen::Vector2f dock_target(const Element& e, const ElementPose& v, const CostConfig& cfg) {
  const Eigen::Vector2f& d = e.dock_dir;
  const Eigen::Vector2f u(std::cos(v.alpha), std::sin(v.alpha)), w(-u.y(), u.x());
  const float half = 0.5f * v.s * (e.width * std::abs(u.dot(d)) + e.height * std::abs(w.dot(d)));
  return e.anchor + d * (e.dock_reach + cfg.dock_gap + half);
}

double dock_excess(const Element& e, const Eigen::Vector2f& centre, const CostConfig& cfg) {
  if (e.dock_dir.squaredNorm() <= 0) return 0;
  const Eigen::Vector2f off = centre - e.anchor;
  // Distance outside the wedge |angle(off, dir)| <= dock_wedge, measured across it.
  const double along = off.dot(e.dock_dir), across = std::abs(off.x() * e.dock_dir.y() - off.y() * e.dock_dir.x());
  const double c = std::cos(cfg.dock_wedge), s = std::sin(cfg.dock_wedge);
  return std::max(0.0, across * c - along * s);
}

ElementCosts element_costs(const CostMap& map, const Element& e, const ElementPose& v, const CostConfig& cfg) {
  ElementCosts c;
  c.coverage = map.cover(element_rect(e, v), e.viewer);
  c.c_P = c.coverage.mean_p / 255.0;
  c.c_vis = c.coverage.hidden_fraction;
  c.hidden_excess = std::max(0.0, c.c_vis - cfg.max_hidden);
  const bool docked = e.dock_dir.squaredNorm() > 0;
  const Eigen::Vector2f goal = docked ? dock_target(e, v, cfg) : e.anchor;
  c.c_pos = std::min(1.0, static_cast<double>((v.centre() - goal).norm()) / cfg.distance_norm);
  c.dock_excess = dock_excess(e, v.centre(), cfg);
  c.c_angle = normalised_angle_cost(v.alpha, e.facing);
  c.c_scale = normalised_scale_cost(e, v.s);
  c.weighted = e.w_P * c.c_P + e.w_pos * c.c_pos + e.w_angle * c.c_angle + e.w_scale * c.c_scale + cfg.visibility_weight * c.c_vis;
  return c;
}

namespace {

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

}  // namespace

double overlap_area(const RotatedRect& a, const RotatedRect& b) {
  // Quick reject by bounding circles, then by separating axes (exact for rectangles).
  const float ra = std::sqrt(a.half_w * a.half_w + a.half_h * a.half_h), rb = std::sqrt(b.half_w * b.half_w + b.half_h * b.half_h);
  if ((a.centre - b.centre).squaredNorm() >= (ra + rb) * (ra + rb)) return 0;
  if (!rects_intersect(a, b)) return 0;
  // Sutherland–Hodgman: clip a against each edge of b (both counter-clockwise). A quadrilateral
  // clipped by four half-planes has at most 8 vertices; fixed buffers, no allocation.
  std::array<Eigen::Vector2d, 12> buf_a, buf_b;
  size_t n = 0;
  for (const auto& p : a.corners()) buf_a[n++] = p.cast<double>();
  Eigen::Vector2d* poly = buf_a.data();
  Eigen::Vector2d* out = buf_b.data();
  const auto bc = b.corners();
  for (int k = 0; k < 4 && n > 0; ++k) {
    const Eigen::Vector2d e0 = bc[k].cast<double>(), e1 = bc[(k + 1) % 4].cast<double>();
    const Eigen::Vector2d d = e1 - e0;
    size_t m = 0;
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector2d& p = poly[i];
      const Eigen::Vector2d& q = poly[(i + 1) % n];
      const double sp = cross(d, p - e0), sq = cross(d, q - e0);
      if (sp >= 0 && m < 12) out[m++] = p;
      if ((sp >= 0) != (sq >= 0) && m < 12) out[m++] = p + (q - p) * (sp / (sp - sq));
    }
    std::swap(poly, out);
    n = m;
  }
  double area = 0;
  for (size_t i = 0; i < n; ++i) area += cross(poly[i], poly[(i + 1) % n]);
  return std::max(0.0, 0.5 * area);
}

bool rects_intersect(const RotatedRect& a, const RotatedRect& b) {
  // Separating axis theorem over the four edge normals.
  const Eigen::Vector2f d = b.centre - a.centre;
  const Eigen::Vector2f au(std::cos(a.alpha), std::sin(a.alpha)), av(-au.y(), au.x());
  const Eigen::Vector2f bu(std::cos(b.alpha), std::sin(b.alpha)), bv(-bu.y(), bu.x());
  auto separated = [&](const Eigen::Vector2f& axis) {
    const float ea = a.half_w * std::abs(au.dot(axis)) + a.half_h * std::abs(av.dot(axis));
    const float eb = b.half_w * std::abs(bu.dot(axis)) + b.half_h * std::abs(bv.dot(axis));
    return std::abs(d.dot(axis)) >= ea + eb;
  };
  return !(separated(au) || separated(av) || separated(bu) || separated(bv));
}

bool segments_cross(const Eigen::Vector2f& p0, const Eigen::Vector2f& p1, const Eigen::Vector2f& q0, const Eigen::Vector2f& q1) {
  auto orient = [](const Eigen::Vector2f& a, const Eigen::Vector2f& b, const Eigen::Vector2f& c) {
    return static_cast<double>(b.x() - a.x()) * (c.y() - a.y()) - static_cast<double>(b.y() - a.y()) * (c.x() - a.x());
  };
  const double d1 = orient(q0, q1, p0), d2 = orient(q0, q1, p1), d3 = orient(p0, p1, q0), d4 = orient(p0, p1, q1);
  return ((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0));
}

double point_segment_distance(const Eigen::Vector2f& p, const Eigen::Vector2f& a, const Eigen::Vector2f& b) {
  const Eigen::Vector2d ab = (b - a).cast<double>(), ap = (p - a).cast<double>();
  const double L2 = ab.squaredNorm();
  const double t = L2 > 0 ? std::clamp(ap.dot(ab) / L2, 0.0, 1.0) : 0.0;
  return (ap - t * ab).norm();
}

}  // namespace flowput::layout
