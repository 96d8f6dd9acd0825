#pragma once
// The table that hands and arms cover, and what projectability means there.
//
// A hand or arm over the table hides the table from the camera twice: under its points, and in
// the camera's shadow of them (the table behind the hand along the camera's rays). What the
// colour and depth cameras see there is the hand (skin, its edges), not the table, so P measured
// there says nothing about the table; and a hand is transient (§4.1.3). The layout must neither
// flee an arm on its way to an element (P would turn bad under it) nor settle where a hand rests.
// Both the server and the demo loop apply the same two steps: body_cells, then BodyHeldP.
//
// Pure computation (values in, results out); BodyHeldP keeps state; not thread-safe.
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <span>

#include "surface/table_grid.hpp"

namespace flowput::surface {

// 255 where a body point (table frame, metres) or its shadow from the camera at `camera_table`
// falls, grown by `margin` metres (at least one cell); empty when there are no points.
cv::Mat1b body_cells(const TableGrid& grid, std::span<const Eigen::Vector3f> points_table, const Eigen::Vector3f& camera_table,
                     float margin);

// Projectability under the body held from before it: cells covered now keep the P they had the
// last time they were not covered (on the first frame, or after a change of grid, P as measured).
class BodyHeldP {
 public:
  // P (CV_8U, the grid's size) with the covered cells replaced by their held values; `body`
  // empty or of another size = nothing covered.
  cv::Mat1b apply(const cv::Mat1b& P, const cv::Mat1b& body);
  void reset() { kept_.release(); }

 private:
  cv::Mat1b kept_;  // P as last returned
};

}  // namespace flowput::surface
