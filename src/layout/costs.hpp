#pragma once
// The costs of one element's pose (§5.2.1), each normalised to [0, 1] (§5.2.2), and the hard
// constraints (no overlap, not on a tangible, inside the table map).
//
//   c_P     = mean P over the element's rotated rectangle / 255. Area outside the map counts as
//             255 (nothing can be projected there). Computed exactly per map row from an
//             integral image: each row of cells the rectangle crosses contributes the integral
//             of P between the rectangle's two edges on that row (piecewise linear within a cell,
//             so c_P moves continuously with x). O(rows crossed), about 40 rows for 8 cm at 2 mm.
//             Tall rectangles clear of obstacles and map edges are summed over bands of a few
//             rows instead (CoverConfig), ≈ 4× fewer steps.
//   c_pos   = min(1, |centre − anchor| / distance_norm)  (Euclidean, §5.2.1; default 0.5 m)
//   c_angle = |wrap(α − α_d)| / π                         (wrapped into [0, π], so in [0, 1])
//   c_scale = |s − s_d| / max(s_d − s_min, s_max − s_d)   (the largest deviation the bounds allow;
//             0 when s_min = s_d = s_max)
//   crossings: how many leader lines (anchor → element centre) this element's line crosses, plus
//             how many other anchors it passes within anchor_radius of (§8.4: "Lines intersect
//             other landmarks"). A count, weighted by CostConfig::crossing_weight.
//
// Obstacles (tangibles' footprints) are never covered: any obstacle cell whose row centre lies
// under the rectangle makes the pose infeasible; so does any part of it off the map, and any
// overlap with another element (rectangles grown by min_gap / 2).
// Thread safety: CostMap is immutable after construction; concurrent reads are safe. Lifetime:
// CostMap shares (does not copy) the pixels of the cv::Mat it was given; keep them unchanged.
#include <opencv2/core.hpp>

#include <array>
#include <string>
#include <vector>

#include "layout/element.hpp"
#include "layout/sight.hpp"
#include "surface/table_grid.hpp"

namespace flowput::layout {

// The hand and forearm a user covers the table with when touching (layout/arm.hpp: the shape and
// where its dimensions come from).
struct ArmConfig {
  float hand_radius = 0.045f;     // metres: the hand's disc
  float hand_offset = 0.07f;      // metres from the touch point to the disc's centre, towards the shoulder
  float hand_lateral = 0.015f;    // metres the disc's centre lies to the hand's outer side (right for a right hand)
  float forearm_width = 0.07f;    // metres
  float forearm_length = 0.27f;   // metres from the wrist (the disc's centre) towards the shoulder
  float shoulder_offset = 0.19f;  // metres from the eye to the touching hand's shoulder, sideways
  // As the viewer's eye sees them: the hand's disc and the wrist at hand_height, the elbow at
  // elbow_height above the table, projected from the eye onto the table (0 and 0: the footprint).
  float hand_height = 0.06f;      // metres
  float elbow_height = 0.15f;     // metres
  int circle_sides = 16;          // the disc as an equal-area regular polygon of this many sides (8..32)
};

struct CostConfig {
  float distance_norm = 0.5f;    // metres: c_pos reaches 1 at this distance from the anchor
  float min_gap = 0.004f;        // metres kept free between two elements
  float anchor_radius = 0.01f;   // metres: a leader line passing this close to another anchor crosses it
  float crossing_weight = 0.3f;  // cost per leader-line crossing
  // Visibility (layout/sight.hpp): the share of an element its viewer cannot see. Above
  // max_hidden the pose is infeasible (the target: ≥ 95 % of every shown element visible to its
  // viewer); below it, visibility_weight per unit of hidden share still prefers the fully seen.
  float max_hidden = 0.05f;      // share of the element's area
  float visibility_weight = 1.0f;  // cost per unit of hidden share (1 = the whole element hidden costs as much as c_P = 1)
  float dock_gap = 0.01f;        // metres between a docked element and its object's outline
  float dock_wedge = 0.7854f;    // radians: a docked element's centre stays within this of its docking direction (seen from the anchor)
  ArmConfig arm;                 // the arm of an element's viewer touching it (Element::touched; CostMap::set_viewers)
  float arm_weight = 1.0f;       // cost per unit of c_arm and of c_arm_self (shares of the element's area)
};

// A rectangle in the table frame: centre, half width along (cos α, sin α), half height across.
struct RotatedRect {
  Eigen::Vector2f centre = Eigen::Vector2f::Zero();
  float half_w = 0, half_h = 0;  // metres
  float alpha = 0;               // radians
  std::array<Eigen::Vector2f, 4> corners() const;  // counter-clockwise
};

RotatedRect element_rect(const Element& e, const ElementPose& v, float grow = 0.0f);

// What the rectangle covers on the map.
struct Coverage {
  double mean_p = 255;           // 0..255, off-map area counted as 255
  double obstacle_cells = 0;     // obstacle area under it, in cells (0 = feasible)
  double outside_fraction = 0;   // share of its area off the map
  double area_cells = 0;         // its area as measured row by row, in cells
  double hidden_fraction = 0;    // share of its area hidden from its viewer (CostMap::set_hidden); 0 without one
};

// How CostMap::cover integrates c_P. Rectangles at least band_min_height tall (rotated: the
// height of their bounding box), wholly on the map and with no obstacle cell in their bounding box,
// are summed over bands of band_rows rows, each band's interval between the rectangle's edges
// taken on its middle line (one integral-image lookup per band end instead of per row); all
// others row by row as before. Feasibility (obstacles, off-map) is always the row-by-row one.
// band_rows = 1 turns banding off. The mean P's deviation from row by row is bounded in
// tests/layout/costs_test.cpp.
struct CoverConfig {
  int band_rows = 4;               // rows per band (grid rows; 4 × 2 mm = 8 mm)
  float band_min_height = 0.03f;   // metres: shorter rectangles are summed row by row
};

class CostMap {
 public:
  // P: rows × cols of the grid, 0 very good .. 255 unusable. obstacles: same size, non-zero =
  // a tangible's footprint; may be empty (no obstacles). Throws InputError when a size does not
  // match the grid or a type is not 8-bit single channel.
  CostMap(const surface::TableGrid& grid, const cv::Mat& P, const cv::Mat& obstacles, const CoverConfig& cover = {});

  // A new map of the same grid, reusing this one's buffers (same checks).
  void assign(const cv::Mat& P, const cv::Mat& obstacles);

  const surface::TableGrid& grid() const { return grid_; }
  const cv::Mat1b& P() const { return P_; }
  const cv::Mat1b& obstacles() const { return obstacles_; }

  // `viewer`: index into the masks of set_hidden() whose hidden share is measured (−1: none).
  Coverage cover(const RotatedRect& r, int viewer = -1) const;
  // Row by row, always (the reference the banded sum is tested against).
  Coverage cover_exact(const RotatedRect& r, int viewer = -1) const;

  // Cells hidden from each viewer (layout/sight.hpp hidden_from; non-zero = hidden), one mask per
  // viewer, each the grid's size; the viewer's index is Element::viewer. Replaces earlier masks;
  // an empty list removes them. Throws InputError for a mask of another size or type.
  void set_hidden(const std::vector<cv::Mat1b>& hidden_per_viewer);
  int viewer_count() const { return static_cast<int>(int_hidden_.size()); }
  // The viewers themselves (their eyes and hands: the arm an element's viewer touches it with,
  // layout/arm.hpp), indexed like the masks; independent of set_hidden. Empty: no arms.
  void set_viewers(std::vector<Viewer> viewers) { viewers_ = std::move(viewers); }
  const Viewer* viewer(int i) const { return i >= 0 && i < static_cast<int>(viewers_.size()) ? &viewers_[static_cast<size_t>(i)] : nullptr; }
  // A copy whose obstacles are this map's and `extra`'s non-zero cells (fresh P and obstacle
  // integral images; hidden masks and viewers shared). Throws InputError for a mask of another size.
  CostMap with_obstacles(const cv::Mat1b& extra) const;
  // Axis-aligned box of cells [c0, c1) × [r0, r1) (clamped to the map; off-map cells count as
  // 255 and as no obstacle): sum of P and obstacle cells, O(1) through the integral images.
  struct BoxSums {
    double p_sum = 0, obstacle_cells = 0, cells = 0, outside_cells = 0;
    double hidden_cells = 0;  // cells hidden from `viewer` (0 without one)
  };
  BoxSums box(int c0, int r0, int c1, int r1, int viewer = -1) const;
  // The viewer's integral image of hidden cells (as integral_P), or nullptr for −1 or no such viewer.
  const cv::Mat1i* integral_hidden(int viewer) const;
  // The integral images box() reads: (rows + 1) × (cols + 1), entry (r, c) = sum over cells
  // [0, c) × [0, r) of P and of obstacle cells (for scans that read many boxes of one size).
  const cv::Mat1i& integral_P() const { return int_p_; }
  const cv::Mat1i& integral_obstacles() const { return int_obs_; }

 private:
  surface::TableGrid grid_;
  cv::Mat1b P_, obstacles_, no_obstacles_;
  cv::Mat1i int_p_, int_obs_;  // (rows + 1) × (cols + 1) integral images
  std::vector<cv::Mat1i> int_hidden_;  // per viewer, the same for its hidden cells
  std::vector<Viewer> viewers_;
  int band_rows_ = 1;
  double band_min_rows_ = 0;   // band_min_height in rows
  Coverage cover_impl(const RotatedRect& r, bool banding, int viewer) const;
  // Whether any cell the row sums of a rectangle (centre qcx, qcy and half extents, cells) read
  // is hidden in `hid` (an integral image).
  bool any_hidden(const cv::Mat1i& hid, double qcx, double qcy, double ext_x, double ext_y) const;
  Coverage cover_banded(double qcx, double qcy, double ux, double uy, double vx, double vy, double hw, double hh, double ext_y,
                        const cv::Mat1i* hid) const;
  Coverage cover_rows(double qcx, double qcy, double ux, double uy, double vx, double vy, double hw, double hh, double ext_y,
                      const cv::Mat1i* hid) const;
};

struct ElementCosts {
  double c_P = 1, c_pos = 0, c_angle = 0, c_scale = 0;  // each in [0, 1]
  double c_vis = 0;      // share of the element hidden from its viewer, in [0, 1] (0 without a viewer)
  // The arm (layout/arm.hpp) when the element's viewer touches it, as shares of its area: of the
  // other shown elements it covers plus of it that their arms cover (capped at 1), and of itself.
  double c_arm = 0, c_arm_self = 0;
  int crossings = 0;
  double weighted = 0;   // w_P c_P + w_pos c_pos + w_angle c_angle + w_scale c_scale + visibility_weight c_vis + arm_weight (c_arm + c_arm_self) + crossing_weight · crossings
  double hidden_excess = 0;  // c_vis above CostConfig::max_hidden (0 = seen well enough)
  double dock_excess = 0;    // metres a docked element's centre lies outside its docking wedge (0 = on its side)
  Coverage coverage;
  double overlap_m2 = 0;  // area overlapping other elements (grown by min_gap / 2), square metres
  bool feasible() const {
    return coverage.obstacle_cells <= 0 && coverage.outside_fraction <= 0 && overlap_m2 <= 0 && hidden_excess <= 0 && dock_excess <= 0;
  }
};

// The four normalised costs and the coverage; crossings and overlap stay 0 (they need the others).
ElementCosts element_costs(const CostMap& map, const Element& e, const ElementPose& v, const CostConfig& cfg);

// Where a docked element wants its centre: just beyond its object's outline on its side, at the
// element's half extent along the docking direction (at pose v's angle and scale), plus dock_gap.
Eigen::Vector2f dock_target(const Element& e, const ElementPose& v, const CostConfig& cfg);
// Metres the point lies outside the docking wedge of e (0 inside, or when e is not docked).
double dock_excess(const Element& e, const Eigen::Vector2f& centre, const CostConfig& cfg);

double normalised_angle_cost(float alpha, float facing);
double normalised_scale_cost(const Element& e, float s);

// Area of the intersection of two rotated rectangles (convex polygon clipping), square metres.
double overlap_area(const RotatedRect& a, const RotatedRect& b);
// True when the two rectangles' interiors intersect (separating axes; touching edges do not).
bool rects_intersect(const RotatedRect& a, const RotatedRect& b);
// True when segments p0–p1 and q0–q1 cross at a point interior to both (touching ends do not count).
bool segments_cross(const Eigen::Vector2f& p0, const Eigen::Vector2f& p1, const Eigen::Vector2f& q0, const Eigen::Vector2f& q1);
double point_segment_distance(const Eigen::Vector2f& p, const Eigen::Vector2f& a, const Eigen::Vector2f& b);

}  // namespace flowput::layout
