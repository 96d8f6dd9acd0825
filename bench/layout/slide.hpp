#pragma once
// Interference, second half (§5.1.5, issue 5): a printed document slid under a projected UI
// element is noticed and the element moves off it. Used by layout_bench (`slide`) and by the
// layout tests (tests/layout/slide_test.cpp), so that both run the same experiment.
//
// The simulator's white table with a projector; a document (A5) whose centre slides along a path
// (TableTextureSpec::Item::path) towards the element's anchor. Every frame:
//   1. the projector shows the elements where the layout put them (bright photos; the colour
//      camera sees them, the IR image does not);
//   2. the table map of the frame goes into the ProjectabilityCache with the projector's lit cells
//      (surface::projector_footprint) as its projected mask;
//   3. the cache's P is the layout's map and its stale cells (IR changed under the projection,
//      not yet seen clean) are the layout's obstacles — the cache asks its caller to move content
//      off them; Layout::update places the elements.
// Measured against the simulator's ground truth (the document's pose at each frame and its own
// texture): the frames during which ink of the document lies under the photo as projected in that
// frame (the poses of the previous frame's update), on a 1 mm raster of the photo.
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace flowput::bench {

struct SlideConfig {
  int frames = 120;          // at 30 Hz
  float start_s = 0.5f;      // seconds: the document starts to slide
  float speed = 0.10f;       // m/s
  bool pictures = true;      // fill SlideResult::picture
};

struct SlideResult {
  int first_under = -1;          // first frame with ink under the photo (−1: never)
  int longest_under = 0;         // frames: the longest run of consecutive frames with an overlap (N)
  int frames_under = 0;          // frames with an overlap in all
  int moves = 0;                 // updates in which the photo's target changed
  double still_path_mm = 0;      // path of every element before the document reaches the projection
  double label_path_mm = 0;      // path of the second element (far from the document) over the whole run
  double p_under_before = 0;     // mean cached P under the photo, last frame before the document arrives
  double p_doc_when_under = 0;   // mean cached P over the printed part inside the photo at first_under
  int frames_before = 0;         // frames counted for still_path_mm
  double final_overlap_cm2 = 0;  // ink under the photo at the last frame
  cv::Mat3b picture;             // before / document under / after (BGR)
};

SlideResult run_slide(const SlideConfig& cfg = {});

}  // namespace flowput::bench
