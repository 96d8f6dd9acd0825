#pragma once
// The table map's grid (DESIGN.md "Units, frames, names"): a top-down raster over the table frame,
// `cell` metres a cell (default 2 mm), covering [x_min, x_min + cols·cell] × [y_min, y_min + rows·cell].
//
// Row 0 is the north edge (largest y), so an image of the grid reads like a map seen from above
// with the user's side (south, −y) at the bottom; column 0 is the west edge (smallest x).
// Cell (col, row) has its centre at (x_min + (col + ½)·cell, y_max − (row + ½)·cell).
//
// Surface (projectability) and layout both work on this grid, in metres, independent of any
// camera's resolution. Header-only: a value type.
#include <Eigen/Core>
#include <cmath>

namespace flowput::surface {

struct TableGrid {
  float x_min = -0.8f, y_min = -0.5f;  // metres, table frame: the south-west corner
  float cell = 0.002f;                  // metres per cell
  int cols = 800, rows = 500;

  float x_max() const { return x_min + static_cast<float>(cols) * cell; }
  float y_max() const { return y_min + static_cast<float>(rows) * cell; }

  // Centre of a cell, table frame (z = 0).
  Eigen::Vector2f centre(int col, int row) const {
    return {x_min + (static_cast<float>(col) + 0.5f) * cell, y_max() - (static_cast<float>(row) + 0.5f) * cell};
  }
  // Continuous cell coordinates of a table point: (col, row) with cell centres at integers + ½.
  Eigen::Vector2f to_cell(const Eigen::Vector2f& p_table) const {
    return {(p_table.x() - x_min) / cell, (y_max() - p_table.y()) / cell};
  }
  bool contains(const Eigen::Vector2f& p_table) const {
    return p_table.x() >= x_min && p_table.x() < x_max() && p_table.y() >= y_min && p_table.y() < y_max();
  }
  // A grid of `cell` metres covering the rectangle [x0, x1] × [y0, y1] (rounded out to whole cells).
  static TableGrid covering(float x0, float y0, float x1, float y1, float cell = 0.002f) {
    TableGrid g;
    g.x_min = x0;
    g.y_min = y0;
    g.cell = cell;
    g.cols = static_cast<int>(std::ceil((x1 - x0) / cell));
    g.rows = static_cast<int>(std::ceil((y1 - y0) / cell));
    return g;
  }
};

}  // namespace flowput::surface
