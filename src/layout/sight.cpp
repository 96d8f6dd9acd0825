#include "layout/sight.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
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

// The grid k times coarser, aligned at the north-west corner (row 0 is the north edge), and the
// highest height of each k × k block (NaN as the table).
void hidden_coarse(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector3f& source, const SightConfig& cfg,
                   cv::Mat1b& hidden) {
  const int k = cfg.cell_factor;
  surface::TableGrid cg;
  cg.cell = grid.cell * static_cast<float>(k);
  cg.cols = (grid.cols + k - 1) / k;
  cg.rows = (grid.rows + k - 1) / k;
  cg.x_min = grid.x_min;
  cg.y_min = grid.y_max() - static_cast<float>(cg.rows) * cg.cell;
  static thread_local cv::Mat1f ch;
  static thread_local cv::Mat1b coarse;
  ch.create(cg.rows, cg.cols);
  ch.setTo(0.0f);
  for (int r = 0; r < grid.rows; ++r) {
    const float* hrow = height[r];
    float* crow = ch[r / k];
    for (int c = 0, cc = 0, j = 0; c < grid.cols; ++c) {
      if (hrow[c] > crow[cc]) crow[cc] = hrow[c];  // NaN never wins
      if (++j == k) j = 0, ++cc;
    }
  }
  SightConfig fine = cfg;
  fine.cell_factor = 1;
  hidden_from(cg, ch, source, coarse, fine);
  hidden.create(grid.rows, grid.cols);
  for (int r = 0; r < grid.rows; ++r) {
    const float* hrow = height[r];
    const std::uint8_t* crow = coarse[r / k];
    std::uint8_t* out = hidden[r];
    for (int c = 0, cc = 0, j = 0; c < grid.cols; ++c) {
      out[c] = hrow[c] >= cfg.min_height ? 0 : crow[cc];
      if (++j == k) j = 0, ++cc;
    }
  }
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
  hidden.create(grid.rows, grid.cols);
  hidden.setTo(0);
  // Longest shadow worth drawing: across the whole map.
  const float max_len = std::hypot(static_cast<float>(grid.cols), static_cast<float>(grid.rows));
  const Eigen::Vector2f s = grid.to_cell(source.head<2>());  // the source above the map, in cells
  const float H = source.z();
  for (int r = 0; r < grid.rows; ++r) {
    const float* hrow = height[r];
    for (int c = 0; c < grid.cols; ++c) {
      const float h = hrow[c];
      if (!(h >= cfg.min_height)) continue;  // low, or NaN (the table)
      const Eigen::Vector2f p(c + 0.5f, r + 0.5f);
      Eigen::Vector2f d = p - s;
      const float dist = d.norm();
      if (dist < 1e-6f) continue;  // right under the source: no shadow
      d /= dist;
      // The shadow's end: h·dist / (H − h) beyond the column (similar triangles), all the way when h ≥ H.
      const float len = h >= H ? max_len : std::min(max_len, h * dist / (H - h));
      for (float t = cfg.step; t <= len; t += cfg.step) {
        const int x = static_cast<int>(std::floor(p.x() + t * d.x())), y = static_cast<int>(std::floor(p.y() + t * d.y()));
        if (x < 0 || y < 0 || x >= grid.cols || y >= grid.rows) break;
        hidden(y, x) = 255;
      }
    }
  }
  // Segments from neighbouring columns fan out away from the source and can leave one-cell gaps
  // between them far behind a tall object: a 3 × 3 closing fills those (and grows no convex edge).
  static thread_local cv::Mat1b closed;
  cv::morphologyEx(hidden, closed, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
  closed.copyTo(hidden);
  // The columns themselves are not table.
  for (int r = 0; r < grid.rows; ++r) {
    const float* hrow = height[r];
    std::uint8_t* out = hidden[r];
    for (int c = 0; c < grid.cols; ++c)
      if (hrow[c] >= cfg.min_height) out[c] = 0;
  }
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
