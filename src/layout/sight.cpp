#include "layout/sight.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

#include "core/error.hpp"

namespace flowput::layout {

const char* to_string(Hand h) { return h == Hand::left ? "left" : "right"; }

namespace {

float height_at(const cv::Mat1f& height, int col, int row) {
  const float h = height(row, col);
  return std::isfinite(h) ? h : 0.0f;
}

Eigen::Vector2f grid_centre(const surface::TableGrid& g) { return {0.5f * (g.x_min + g.x_max()), 0.5f * (g.y_min + g.y_max())}; }

void check_height(const surface::TableGrid& grid, const cv::Mat1f& height) {
  if (height.rows != grid.rows || height.cols != grid.cols)
    throw InputError("height map", "must be the grid's size, " + std::to_string(grid.rows) + " x " + std::to_string(grid.cols) +
                                       "; got " + std::to_string(height.rows) + " x " + std::to_string(height.cols));
}

}  // namespace

std::vector<Viewer> default_seats(const surface::TableGrid& g, const SightConfig& cfg) {
  const Eigen::Vector2f c = grid_centre(g);
  const float d = cfg.seat_distance, z = cfg.seat_height;
  return {{"south", {c.x(), g.y_min - d, z}, Hand::right},
          {"east", {g.x_max() + d, c.y(), z}, Hand::right},
          {"north", {c.x(), g.y_max() + d, z}, Hand::right},
          {"west", {g.x_min - d, c.y(), z}, Hand::right}};
}

Viewer seat(const surface::TableGrid& grid, const std::string& name, const SightConfig& cfg) {
  for (const Viewer& v : default_seats(grid, cfg))
    if (v.name == name) return v;
  throw InputError("viewer '" + name + "'", "no such seat: the seats are south, east, north and west");
}

void check_viewer(const surface::TableGrid& grid, const Viewer& v, const SightConfig& cfg) {
  const std::string where = "viewer '" + v.name + "'";
  if (!v.eye.allFinite()) throw InputError(where, "the eye's position is not finite");
  if (!(v.eye.z() > 0)) throw InputError(where, "the eye must be above the table (z > 0), got z = " + std::to_string(v.eye.z()) + " m");
  const float d = (v.eye.head<2>() - grid_centre(grid)).norm();
  if (d > cfg.max_distance)
    throw InputError(where, "the eye is " + std::to_string(d) + " m from the table's centre, outside the room (at most " +
                                std::to_string(cfg.max_distance) + " m)");
}

namespace {

// The shadow of one column (shared by hidden_from and HiddenMask so that both mark exactly the
// same cells). The column is the box of its cell, [c, c+1] × [r, r+1] in cell coordinates, from
// the table to its height h; seen from the source S at height H its shadow on the table is the
// convex hull of its base and its top face projected from S, the same square scaled by
// F = H / (H − h) about S (similar triangles). That hull is the union over t ∈ [0, 1] of the boxes
// (1 − t)·base + t·top, whose four edges move linearly with t: on a row of cells the boxes that
// reach into it are those of an interval of t, and the hull's extent along the row is that of
// the boxes at the interval's ends. Every cell that any part of the hull covers is marked, so a
// cell is hidden as soon as any point of it is (what a ray cast from that point sees).
class ShadowCaster {
 public:
  ShadowCaster(const surface::TableGrid& grid, const Eigen::Vector3f& source, const SightConfig& cfg)
      : cols_(grid.cols), rows_(grid.rows), min_height_(cfg.min_height), H_(source.z()),
        max_len_(std::hypot(static_cast<double>(grid.cols), static_cast<double>(grid.rows))),  // across the whole map
        s_(grid.to_cell(source.head<2>()).cast<double>()) {}
  // Calls mark(x, y) once for every cell (x, y) of column (c, r)'s shadow, height h (none when h
  // is low or NaN). The column's own cell is among them.
  template <class Mark>
  void draw(int c, int r, float h, Mark&& mark) const {
    if (!(h >= min_height_)) return;  // low, or NaN (the table)
    const double dist = std::hypot(c + 0.5 - s_.x(), r + 0.5 - s_.y());
    double F;
    if (h < H_) {
      F = H_ / (H_ - static_cast<double>(h));
    } else {
      // At or above the source: everything behind it. The top face pushed beyond the map's far
      // side (its nearest point farther from the column than the map is across).
      if (dist <= 0.75) return;  // the source inside the column: no line of sight to speak of
      F = 1 + 4 * (max_len_ + dist) / (dist - 0.71);
    }
    const double b[4] = {static_cast<double>(c), c + 1.0, static_cast<double>(r), r + 1.0};  // x0, x1, y0, y1
    double d[4];                                                                              // the top's edges minus the base's
    for (int i = 0; i < 4; ++i) d[i] = (s_[i / 2] + (b[i] - s_[i / 2]) * F) - b[i];
    constexpr double e = 1e-6;  // cells: a hull that only touches a cell's edge does not cover it
    const int j0 = std::max(0, static_cast<int>(std::floor(std::min(b[2], b[2] + d[2]) + e)));
    const int j1 = std::min(rows_ - 1, static_cast<int>(std::ceil(std::max(b[3], b[3] + d[3]) - e)) - 1);
    for (int j = j0; j <= j1; ++j) {
      // The t whose box reaches into row j: y0(t) < j + 1 and y1(t) > j.
      double ta = 0, tb = 1;
      if (!clip(b[2] - (j + 1 - e), d[2], ta, tb) || !clip(j + e - b[3], -d[3], ta, tb)) continue;
      const double xl = b[0] + (d[0] < 0 ? tb : ta) * d[0];
      const double xr = b[1] + (d[1] > 0 ? tb : ta) * d[1];
      const int i0 = std::max(0, static_cast<int>(std::floor(xl + e)));
      const int i1 = std::min(cols_ - 1, static_cast<int>(std::ceil(xr - e)) - 1);
      for (int i = i0; i <= i1; ++i) mark(i, j);
    }
  }

 private:
  // Narrows [ta, tb] to the t with a + t·k < 0; false when none is left.
  static bool clip(double a, double k, double& ta, double& tb) {
    if (k > 0) {
      tb = std::min(tb, -a / k);
    } else if (k < 0) {
      ta = std::max(ta, -a / k);
    } else if (a >= 0) {
      return false;
    }
    return ta <= tb;
  }

  int cols_, rows_;
  float min_height_;
  double H_, max_len_;
  Eigen::Vector2d s_;  // the source above the map, in cells
};

// The shadows of neighbouring columns share their edges, so their union has no gaps: the mask is
// the marks with the columns themselves cleared (they are obstacles, not table). `out` over `roi`
// only, from `marks` (`marks` may be `out`). On a coarse grid (cell_factor > 1) the columns stay
// marked: a coarse column's block also holds low fine cells that may be in its shadow, and the
// spreading back clears the fine columns.
void clear_columns(const cv::Mat1f& height, const cv::Mat1b& marks, cv::Mat1b& out, const cv::Rect& roi, const SightConfig& cfg) {
  if (cfg.cell_factor > 1) {
    if (&marks != &out) marks(roi).copyTo(out(roi));
    return;
  }
  for (int r = roi.y; r < roi.y + roi.height; ++r) {
    const float* hrow = height[r];
    const std::uint8_t* m = marks[r];
    std::uint8_t* o = out[r];
    for (int c = roi.x; c < roi.x + roi.width; ++c) o[c] = hrow[c] >= cfg.min_height ? 0 : m[c];
  }
}

// The grid k times coarser, aligned at the north-west corner (row 0 is the north edge).
surface::TableGrid coarse_grid(const surface::TableGrid& grid, int k) {
  surface::TableGrid cg;
  cg.cell = grid.cell * static_cast<float>(k);
  cg.cols = (grid.cols + k - 1) / k;
  cg.rows = (grid.rows + k - 1) / k;
  cg.x_min = grid.x_min;
  cg.y_min = grid.y_max() - static_cast<float>(cg.rows) * cg.cell;
  return cg;
}

// The highest height of each k × k block (NaN as the table).
void coarse_heights(const cv::Mat1f& height, int k, const surface::TableGrid& cg, cv::Mat1f& ch) {
  ch.create(cg.rows, cg.cols);
  ch.setTo(0.0f);
  for (int r = 0; r < height.rows; ++r) {
    const float* hrow = height[r];
    float* crow = ch[r / k];
    for (int c = 0, cc = 0, j = 0; c < height.cols; ++c) {
      if (hrow[c] > crow[cc]) crow[cc] = hrow[c];  // NaN never wins
      if (++j == k) j = 0, ++cc;
    }
  }
}

// The coarse mask spread back over `roi` of the fine grid; the fine grid's tall cells are not table.
void spread(const cv::Mat1f& height, const cv::Mat1b& coarse, int k, const cv::Rect& roi, const SightConfig& cfg, cv::Mat1b& hidden) {
  for (int r = roi.y; r < roi.y + roi.height; ++r) {
    const float* hrow = height[r];
    const std::uint8_t* crow = coarse[r / k];
    std::uint8_t* out = hidden[r];
    for (int c = roi.x; c < roi.x + roi.width; ++c) out[c] = hrow[c] >= cfg.min_height ? 0 : crow[c / k];
  }
}

void draw_shadows(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector3f& source, cv::Mat1b& hidden,
                  const SightConfig& cfg) {
  hidden.create(grid.rows, grid.cols);
  hidden.setTo(0);
  const ShadowCaster caster(grid, source, cfg);
  for (int r = 0; r < grid.rows; ++r) {
    const float* hrow = height[r];
    for (int c = 0; c < grid.cols; ++c) caster.draw(c, r, hrow[c], [&](int x, int y) { hidden(y, x) = 255; });
  }
  clear_columns(height, hidden, hidden, cv::Rect(0, 0, grid.cols, grid.rows), cfg);
}

void hidden_coarse(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector3f& source, const SightConfig& cfg,
                   cv::Mat1b& hidden) {
  const int k = cfg.cell_factor;
  const surface::TableGrid cg = coarse_grid(grid, k);
  static thread_local cv::Mat1f ch;
  static thread_local cv::Mat1b coarse;
  coarse_heights(height, k, cg, ch);
  draw_shadows(cg, ch, source, coarse, cfg);
  hidden.create(grid.rows, grid.cols);
  spread(height, coarse, k, cv::Rect(0, 0, grid.cols, grid.rows), cfg, hidden);
}

bool same_grid(const surface::TableGrid& a, const surface::TableGrid& b) {
  return a.x_min == b.x_min && a.y_min == b.y_min && a.cell == b.cell && a.cols == b.cols && a.rows == b.rows;
}

bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void grow(cv::Rect& box, int x, int y) {
  if (box.empty()) {
    box = cv::Rect(x, y, 1, 1);
    return;
  }
  const int x0 = std::min(box.x, x), y0 = std::min(box.y, y);
  box = cv::Rect(x0, y0, std::max(box.x + box.width, x + 1) - x0, std::max(box.y + box.height, y + 1) - y0);
}

}  // namespace

cv::Mat1b hidden_from(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector3f& source,
                      const SightConfig& cfg) {
  cv::Mat1b out;
  hidden_from(grid, height, source, out, cfg);
  return out;
}

void hidden_from(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector3f& source, cv::Mat1b& hidden,
                 const SightConfig& cfg) {
  check_height(grid, height);
  if (cfg.cell_factor > 1) return hidden_coarse(grid, height, source, cfg, hidden);
  draw_shadows(grid, height, source, hidden, cfg);
}

const cv::Mat1b& HiddenMask::update(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector3f& source) {
  check_height(grid, height);
  stats_ = {};
  const int k = cfg_.cell_factor;
  if (k <= 1) {
    cv::Rect dirty;
    update_core(grid, height, source, dirty);
    return core_;
  }
  // Coarse: the fine rows that changed, the coarse mask kept incrementally, spread back where
  // either changed.
  const cv::Rect all(0, 0, grid.cols, grid.rows);
  cv::Rect fine_dirty;
  const bool fresh = fine_height_.size() != height.size() || out_.size() != height.size() || !valid_ || !same_grid(grid, grid_fine_);
  if (!fresh)
    for (int r = 0; r < grid.rows; ++r)
      if (std::memcmp(height[r], fine_height_[r], sizeof(float) * static_cast<size_t>(grid.cols)) != 0) {
        grow(fine_dirty, 0, r);
        grow(fine_dirty, grid.cols - 1, r);
      }
  if (!fresh && fine_dirty.empty() && source == source_) return out_;
  height.copyTo(fine_height_);
  grid_fine_ = grid;
  const surface::TableGrid cg = coarse_grid(grid, k);
  coarse_heights(height, k, cg, coarse_height_);
  cv::Rect dirty;
  update_core(cg, coarse_height_, source, dirty);
  out_.create(grid.rows, grid.cols);
  if (fresh || stats_.full) {
    spread(height, core_, k, all, cfg_, out_);
  } else {
    const cv::Rect up = dirty.empty() ? cv::Rect() : cv::Rect(dirty.x * k, dirty.y * k, dirty.width * k, dirty.height * k) & all;
    if (!up.empty()) spread(height, core_, k, up, cfg_, out_);
    if (!fine_dirty.empty()) spread(height, core_, k, fine_dirty, cfg_, out_);
  }
  return out_;
}

void HiddenMask::update_core(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector3f& source, cv::Rect& dirty) {
  const bool same = valid_ && same_grid(grid, grid_) && source == source_ && height_.size() == height.size();
  if (same && redraw_changed(grid, height, source, dirty)) return;
  redraw_all(grid, height, source);
  dirty = cv::Rect(0, 0, grid.cols, grid.rows);
}

void HiddenMask::redraw_all(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector3f& source) {
  SightConfig cfg = cfg_;
  cfg.cell_factor = 1;
  count_.create(grid.rows, grid.cols);
  count_.setTo(0);
  const ShadowCaster caster(grid, source, cfg);
  tall_ = 0;
  for (int r = 0; r < grid.rows; ++r) {
    const float* hrow = height[r];
    for (int c = 0; c < grid.cols; ++c) {
      tall_ += hrow[c] >= cfg.min_height;
      caster.draw(c, r, hrow[c], [&](int x, int y) { ++count_(y, x); });
    }
  }
  marks_.create(grid.rows, grid.cols);
  cv::compare(count_, 0, marks_, cv::CMP_GT);
  core_.create(grid.rows, grid.cols);
  clear_columns(height, marks_, core_, cv::Rect(0, 0, grid.cols, grid.rows), cfg_);
  height.copyTo(height_);
  grid_ = grid;
  source_ = source;
  valid_ = true;
  stats_.full = true;
  stats_.columns = tall_;
  stats_.closed = cv::Rect(0, 0, grid.cols, grid.rows);
}

bool HiddenMask::redraw_changed(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector3f& source, cv::Rect& dirty) {
  // The columns whose shadow may differ: tall before or now, height not the same bits.
  static thread_local std::vector<cv::Point> changed;
  changed.clear();
  const float lo = cfg_.min_height;
  const size_t limit = static_cast<size_t>(cfg_.redraw_all_share * static_cast<float>(std::max(tall_, 1)));
  static thread_local std::vector<int> rows;
  rows.clear();
  for (int r = 0; r < grid.rows; ++r) {
    const float* now = height[r];
    const float* before = height_[r];
    if (std::memcmp(now, before, sizeof(float) * static_cast<size_t>(grid.cols)) == 0) continue;
    rows.push_back(r);
    for (int c = 0; c < grid.cols; ++c)
      if (!same_bits(now[c], before[c]) && (now[c] >= lo || before[c] >= lo)) {
        changed.emplace_back(c, r);
        if (changed.size() > limit) return false;
      }
  }
  SightConfig cfg = cfg_;
  cfg.cell_factor = 1;
  const ShadowCaster caster(grid, source, cfg);
  cv::Rect flipped;  // cells whose mark appeared or went, and the changed columns themselves
  for (const cv::Point& p : changed) {
    caster.draw(p.x, p.y, height_(p.y, p.x), [&](int x, int y) {
      if (--count_(y, x) == 0) marks_(y, x) = 0, grow(flipped, x, y);
    });
    caster.draw(p.x, p.y, height(p.y, p.x), [&](int x, int y) {
      if (count_(y, x)++ == 0) marks_(y, x) = 255, grow(flipped, x, y);
    });
    grow(flipped, p.x, p.y);
    tall_ += (height(p.y, p.x) >= lo) - (height_(p.y, p.x) >= lo);
  }
  // Low cells that changed but stayed low change nothing in the mask; the map is kept in step.
  for (int r : rows) std::memcpy(height_[r], height[r], sizeof(float) * static_cast<size_t>(grid.cols));
  stats_.columns = static_cast<int>(changed.size());
  if (flipped.empty()) return true;
  dirty = flipped & cv::Rect(0, 0, grid.cols, grid.rows);
  clear_columns(height, marks_, core_, dirty, cfg_);
  stats_.closed = dirty;
  return true;
}

cv::Mat1b outside_projector(const surface::TableGrid& grid, const CameraModel& projector, const Pose& T_table_projector) {
  // Which corners of the cells (a (rows + 1) × (cols + 1) lattice) fall inside the image.
  const Pose T_projector_table = T_table_projector.inverse();
  cv::Mat1b corner_in(grid.rows + 1, grid.cols + 1, std::uint8_t{0});
  const double u_max = projector.width - 0.5, v_max = projector.height - 0.5;  // the image's outer edge (pixel centres at integers)
  for (int r = 0; r <= grid.rows; ++r)
    for (int c = 0; c <= grid.cols; ++c) {
      const Eigen::Vector3f p(grid.x_min + static_cast<float>(c) * grid.cell, grid.y_max() - static_cast<float>(r) * grid.cell, 0.0f);
      const auto uv = projector.project((T_projector_table * p).cast<double>());
      corner_in(r, c) = uv && uv->x() >= -0.5 && uv->y() >= -0.5 && uv->x() <= u_max && uv->y() <= v_max;
    }
  cv::Mat1b out(grid.rows, grid.cols);
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.cols; ++c)
      out(r, c) = corner_in(r, c) && corner_in(r, c + 1) && corner_in(r + 1, c) && corner_in(r + 1, c + 1) ? 0 : 255;
  return out;
}

bool visible_from(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector2f& q,
                  const Eigen::Vector3f& source, const SightConfig& cfg) {
  check_height(grid, height);
  const Eigen::Vector2f a = grid.to_cell(q), b = grid.to_cell(source.head<2>());
  const float dist = (b - a).norm();
  const int steps = static_cast<int>(std::ceil(dist * 4));
  const int qc = static_cast<int>(std::floor(a.x())), qr = static_cast<int>(std::floor(a.y()));
  for (int i = 1; i <= steps; ++i) {
    const float t = static_cast<float>(i) / static_cast<float>(steps);
    const Eigen::Vector2f p = a + t * (b - a);
    const int x = static_cast<int>(std::floor(p.x())), y = static_cast<int>(std::floor(p.y()));
    if (x < 0 || y < 0 || x >= grid.cols || y >= grid.rows) return true;  // left the map: nothing more in the way
    if (x == qc && y == qr) continue;                                      // the point's own cell
    const float h = height_at(height, x, y);
    if (h >= cfg.min_height && h >= t * source.z()) return false;
  }
  return true;
}

const char* to_string(DockSide d) {
  switch (d) {
    case DockSide::left: return "left";
    case DockSide::right: return "right";
    case DockSide::front: return "front";
    case DockSide::back: return "back";
    case DockSide::none: break;
  }
  return "none";
}

DockSide dock_side_from_string(const std::string& name) {
  for (DockSide d : {DockSide::none, DockSide::left, DockSide::right, DockSide::front, DockSide::back})
    if (name == to_string(d)) return d;
  if (name.empty()) return DockSide::none;
  throw InputError("dock '" + name + "'", "no such side: left, right, front, back or none");
}

Eigen::Vector2f dock_direction(DockSide side, const Eigen::Vector2f& at, const Eigen::Vector3f& eye) {
  Eigen::Vector2f front = eye.head<2>() - at;
  if (side == DockSide::none || front.squaredNorm() < 1e-12f) return Eigen::Vector2f::Zero();
  front.normalize();
  const Eigen::Vector2f look = -front, right(look.y(), -look.x());  // the viewer looks along `look`
  switch (side) {
    case DockSide::front: return front;
    case DockSide::back: return -front;
    case DockSide::right: return right;
    case DockSide::left: return -right;
    case DockSide::none: break;
  }
  return Eigen::Vector2f::Zero();
}

float facing_towards(const Eigen::Vector2f& at, const Eigen::Vector3f& eye) {
  const Eigen::Vector2f to_eye = eye.head<2>() - at;
  if (to_eye.squaredNorm() < 1e-12f) return 0.0f;
  // α = 0 has its bottom edge towards −y; the bottom edge's outward normal is (sin α, −cos α).
  const float a = std::atan2(to_eye.y(), to_eye.x()) + std::numbers::pi_v<float> / 2;  // in (−π/2, 3π/2]
  return a > std::numbers::pi_v<float> ? a - 2 * std::numbers::pi_v<float> : a;
}

}  // namespace flowput::layout
