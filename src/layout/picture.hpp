#pragma once
// A picture of a layout in the manner of the paper's Fig. 5: the projectability map as a heat map
// (blue = good, red = bad), tangibles' footprints outlined, elements as grey rotated rectangles,
// anchors as black dots and leader lines from each anchor to its element's edge. North (+y) is up.
// Pure drawing into a cv::Mat (writing the PNG is the caller's: cli, bench).
#include <opencv2/core.hpp>

#include <vector>

#include "layout/costs.hpp"
#include "layout/layout.hpp"

namespace flowput::layout {

struct PictureOptions {
  int pixels_per_cell = 1;   // upscaling of the map (integer)
  bool labels = true;        // element ids
  cv::Mat1b outline;         // optional second mask to outline (e.g. ground-truth clutter), dashed white
};

// `elements` and `result.elements` in the same order (as update() returns them).
cv::Mat3b draw_layout(const CostMap& map, const std::vector<Element>& elements, const LayoutResult& result,
                      const PictureOptions& options = {});

// The point where the leader line from `anchor` meets the element's border (the centre when the
// anchor lies inside).
Eigen::Vector2f leader_end(const RotatedRect& r, const Eigen::Vector2f& anchor);

}  // namespace flowput::layout
