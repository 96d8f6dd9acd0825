#pragma once
// Pictures of the table map and the projectability map, for the CLI, the docs and the benches:
// labelled panels, parts as heat maps in the manner of Fig. 5 (blue = good, red = bad), unseen
// cells grey. Images are OpenCV BGR (ready for cv::imwrite), rows as in the grid (north up).
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "surface/projectability.hpp"
#include "surface/table_map.hpp"

namespace flowput::surface {

// 0 → blue … 255 → red (OpenCV's JET), cells where `seen` is 0 grey; `seen` may be empty.
cv::Mat3b heat_map(const cv::Mat1b& values, const cv::Mat1b& seen = {});

// The table map's colour as BGR, unseen cells grey.
cv::Mat3b color_image(const TableMap& map);

struct Panel {
  std::string label;
  cv::Mat3b image;  // BGR
};
// Panels side by side, `per_row` in a row, each scaled to `panel_width` pixels and captioned.
cv::Mat3b panel_sheet(const std::vector<Panel>& panels, int per_row = 3, int panel_width = 480);

// The colour map, P and its four parts C, L, D, U, captioned with the weights.
cv::Mat3b projectability_sheet(const TableMap& map, const ProjectabilityMap& p, const ProjectabilityConfig& cfg = {},
                               int panel_width = 480);

}  // namespace flowput::surface
