#pragma once
// Edits of a table height map for the layout's benches and tests: what the next map looks like
// after something on the table moved.
#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "surface/table_grid.hpp"

namespace flowput::layout {

// Moves one object of a height map: the cells within `radius` (metres) of `from` that stand above
// the table go to `to` (the table left behind at 0), as a moved mug or tangible appears in the
// next map. Cells moved off the grid are dropped; where moved cells land on others the taller
// height stays.
cv::Mat1f move_object(const surface::TableGrid& g, const cv::Mat1f& height, const Eigen::Vector2f& from, const Eigen::Vector2f& to,
                      float radius);

}  // namespace flowput::layout
