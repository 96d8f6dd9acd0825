#pragma once
// The maximum-space layer (§5.3): the largest connected good surface around a tangible, as the
// clip mask of a context layer fixed to it (a relief map's surroundings, say).
//
// One update, for one tangible (work is confined to its footprint's bounding box grown by
// max_reach, at cells `downsample` times larger, P max-pooled so that a pooled cell is never
// better than any cell in it):
//   1. free = P < threshold; a cell that was in the region at the previous update stays free
//      while P < threshold + hysteresis (temporal smoothing: the border does not flicker with
//      camera noise); the footprint grown by footprint_margin is passable (its own depth edges);
//   2. flood fill: the connected part of free that touches the footprint (8-connected; union-find
//      over runs of free cells);
//   3. close_iterations × (3×3 dilate), then as many erodes: tiny holes close (§5.3: two);
//   4. the contour, approximated by a low-complexity polygon (cv::approxPolyDP,
//      polygon_epsilon), holes smaller than min_hole_area dropped;
//   5. each polygon turned into a closed cubic Bézier curve through its vertices (Catmull–Rom
//      tangents scaled by smoothness);
//   6. clip_mask: the Bézier outline rasterised, intersected with the region (so it never
//      reaches past the region where the curve bulges out at a corner).
// Guarantees (tested): the region and clip mask contain no cell deeper than the closing's reach
// inside bad surface (P ≥ threshold, or threshold + hysteresis for cells kept from the previous
// update); the region contains the footprint.
//
// State: the previous region (for the hysteresis), in table-map cells; one MaxSpace per tangible.
// Not thread-safe.
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "surface/projectability.hpp"

namespace flowput::surface {

struct MaxSpaceConfig {
  float threshold = 64;             // P (0..255) below which a cell is free
  float hysteresis = 16;            // P: a cell in the previous region stays while P < threshold + this
  float footprint_margin = 0.01f;   // metres the footprint is grown by to be passable
  float max_reach = 0.25f;          // metres: the layer reaches at most this far past the footprint's bounding box
  int downsample = 2;               // work on cells this many grid cells wide (1 = full resolution)
  int close_iterations = 2;         // 3×3 dilates, then erodes, closing tiny holes
  float polygon_epsilon = 0.004f;   // metres: approxPolyDP's tolerance
  float min_hole_area = 0.0004f;    // m²: smaller holes are left out of the outline (4 cm²)
  float smoothness = 0.5f;          // 0..1: Bézier handles as a share of the Catmull–Rom tangents (0 = polygon)
};

// A closed curve of n cubic Bézier segments, table frame, metres: points has 3n entries
// p0, a0, b0, p1, a1, b1, … — segment k runs from p_k via handles a_k, b_k to p_{k+1} (p_n = p_0).
struct BezierLoop {
  std::vector<Eigen::Vector2f> points;
  bool hole = false;  // a hole inside an outer loop
  // The curve sampled with `steps` points a segment (a closed polyline, metres).
  std::vector<Eigen::Vector2f> sample(int steps = 8) const;
};

struct MaxSpaceLayer {
  bool ok = false;
  std::string reason;                             // why not, when !ok (e.g. footprint off the grid)
  cv::Rect roi;                                   // grid cells the work covered
  cv::Mat1b region;                               // grid size: 255 = the layer's area (after closing)
  std::vector<std::vector<Eigen::Vector2f>> polygons;  // table metres, one per loop (same order as outline)
  std::vector<BezierLoop> outline;                // the clip shape: outer loops and holes
  cv::Mat1b clip_mask;                            // grid size: the outline rasterised ∩ region
  double area_m2 = 0;                             // of the clip mask
};

class MaxSpace {
 public:
  explicit MaxSpace(const MaxSpaceConfig& cfg = {}) : cfg_(cfg) {}
  // The tangible's footprint as a polygon in the table frame (metres), or as a mask of grid
  // cells (255 = the tangible). Throws InputError when P is empty or the mask's size differs.
  const MaxSpaceLayer& update(const ProjectabilityMap& p, const std::vector<Eigen::Vector2f>& footprint_table);
  const MaxSpaceLayer& update(const ProjectabilityMap& p, const cv::Mat1b& footprint_cells);
  // The layer of the last update. Its region and clip_mask share buffers with the next update's:
  // clone() them to keep them.
  const MaxSpaceLayer& layer() const { return layer_; }
  void reset() {
    previous_.release();
    last_proi_ = {};
  }

 private:
  const MaxSpaceLayer& run(const ProjectabilityMap& p, const cv::Mat1b& footprint, const cv::Rect& footprint_box);
  MaxSpaceConfig cfg_;
  cv::Mat1b foot_full_;  // the polygon overload's footprint mask, and the box it last drew into
  cv::Rect foot_box_;
  cv::Mat1b previous_;  // pooled grid: the previous region
  cv::Rect last_proi_;  // where previous_ was written
  MaxSpaceLayer layer_;
  cv::Mat1b pooled_, rowmax_, free_, foot_, work_;
  struct Run {
    int r, c0, c1;  // row, columns [c0, c1) of a run of free cells
    int parent;     // union-find
  };
  std::vector<Run> runs_;
  std::vector<int> row_first_;
  std::vector<std::uint8_t> keep_;
};

// One-shot (no temporal smoothing).
MaxSpaceLayer compute_max_space(const ProjectabilityMap& p, const std::vector<Eigen::Vector2f>& footprint_table,
                                const MaxSpaceConfig& cfg = {});

// A closed cubic Bézier curve through a closed polygon's vertices (Catmull–Rom tangents × smoothness).
BezierLoop bezier_through(const std::vector<Eigen::Vector2f>& polygon, float smoothness);

}  // namespace flowput::surface
