#pragma once
// Pictures of the demo loop's frames for the video and the contact sheet (OpenCV BGR): the seated
// user's view, and beside it four panels — the depth image, the projectability map with the
// context layer's contour and the elements, the layout (Fig. 5's manner), the projector frame.
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "apps/demo_loop.hpp"

namespace flowput::apps {

// The user's view (its own size; a grey placeholder when the loop renders none) and the four
// panels in a 2 × 2 block of the same height, captioned; `caption` goes on the user's view.
cv::Mat3b demo_panels(const DemoLoop& loop, const DemoFrame& frame, const std::string& caption);

struct SheetTile {
  cv::Mat3b image;
  std::string caption;
};
// Tiles `per_row` to a row, each scaled to `tile_width` pixels, captioned below.
cv::Mat3b contact_sheet(const std::vector<SheetTile>& tiles, int per_row = 3, int tile_width = 640);

}  // namespace flowput::apps
