#pragma once
// Lines of sight over the table's height map: which table cells a viewer's eye sees, and which the
// projector lights (issue "a layout people would choose": visibility and the projector's reach).
//
// A viewer is a point in the table frame (an eye; the projector's centre of projection). A table
// point q (on the surface, z = 0) is hidden from a point S when the segment q → S passes under the
// height map somewhere; the height map is a field of box columns, one per cell. A column of height
// h hides the convex hull of its base and its top face projected from S onto the table (the cell's
// square scaled by H / (H − h) about S, similar triangles; everything behind it when h ≥ S.z).
// `hidden_from` marks every cell that any part of such a hull covers, for every cell taller than
// `min_height`: a cell counts as hidden as soon as any point of it is, so the mask never counts
// less hidden than rays cast from points of the cell. O(tall cells × shadow length), about 1 ms
// for a mug, a car and a box seen from a seat, far less than a ray march from every cell.
// `visible_from` is the ray march itself, for one point: the reference the mask is tested
// against, and what the benchmarks score with.
//
// Frames and units: table frame (z up, metres). Height maps are surface::TableGrid images
// (cv::Mat1f, metres above the table, NaN = not seen, taken as the table itself). Pure
// computation; thread safe (no state).
#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <memory>
#include <string>
#include <vector>

#include "core/camera_model.hpp"
#include "core/pose.hpp"
#include "surface/table_grid.hpp"

namespace flowput::layout {

enum class Hand { right, left };
const char* to_string(Hand h);

// A person at the table: where their eyes are and which hand they touch with.
struct Viewer {
  std::string name;                                   // "south", "north", "east", "west" or the application's
  Eigen::Vector3f eye = Eigen::Vector3f(0, -0.75f, 0.45f);  // table frame, metres (z > 0: above the table)
  Hand hand = Hand::right;
};

struct SightConfig {
  float min_height = 0.003f;   // metres: columns lower than this cast no shadow (the table's own noise)
  float max_distance = 5.0f;   // metres: a viewer farther than this from the grid's centre is refused (outside the room)
  float seat_distance = 0.25f; // metres beyond the map's edge where the default seats' eyes are
  float seat_height = 0.45f;   // metres above the table of the default seats' eyes
  // hidden_from on cells this many times coarser (each the highest of its k × k cells, so a shadow
  // is never missed), the result spread back to the grid: ≈ k³ times less work, the shadow's
  // boundary k cells less exact. 1 = the grid's own cells.
  int cell_factor = 1;
  // HiddenMask: when more than this share of the tall columns changed height since the last
  // update, everything is redrawn (cheaper than taking each old shadow off and drawing the new).
  float redraw_all_share = 0.4f;
};

// The four seats of a table map: south (the user's edge, first), east, north, west; eyes
// `seat_distance` beyond the middle of each edge at `seat_height` (south: 75 cm south of the centre
// of the default 1.6 × 1.0 m map, 45 cm up).
std::vector<Viewer> default_seats(const surface::TableGrid& grid, const SightConfig& cfg = {});
// The default seat of that name, or throws InputError listing the names.
Viewer seat(const surface::TableGrid& grid, const std::string& name, const SightConfig& cfg = {});

// Throws InputError naming the viewer when its eye is not finite, not above the table, or farther
// than cfg.max_distance from the grid's centre.
void check_viewer(const surface::TableGrid& grid, const Viewer& v, const SightConfig& cfg = {});

// Cells of the table hidden from `source` by the height map (255 = hidden, 0 = seen); the tall
// cells themselves are left 0 (they are obstacles, not table). `height` is the grid's size.
cv::Mat1b hidden_from(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector3f& source,
                      const SightConfig& cfg = {});
// The same into `out`, reusing its buffer when it has the grid's size (a fresh mask every update
// costs page faults comparable to the computation itself).
void hidden_from(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector3f& source, cv::Mat1b& out,
                 const SightConfig& cfg = {});

// Recomputes hidden_from's mask incrementally for one source (a viewer's eye, the projector):
// every update compares the height map with the last one and redraws only the shadows of the
// columns whose height changed — the old shadow taken off, the new one drawn — and recomputes the
// mask only on the cells whose marks changed. The result is hidden_from's, bit for bit
// (each cell keeps the count of the shadows covering it; the shadows and the coarsening are the
// same code). A new source, grid or first map redraws everything, as does a
// change of more than `redraw_all_share` of the tall columns (a noisy height map).
class HiddenMask {
 public:
  explicit HiddenMask(const SightConfig& cfg = {}) : cfg_(cfg) {}
  // The mask for `height` seen from `source` (255 = hidden), valid until the next update.
  const cv::Mat1b& update(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector3f& source);
  const cv::Mat1b& mask() const { return cfg_.cell_factor > 1 ? out_ : core_; }
  // What the last update did: everything redrawn, the columns redrawn (of the grid the shadows
  // are drawn on: the coarse one when cell_factor > 1), the box of cells recomputed.
  struct Stats {
    bool full = false;
    int columns = 0;
    cv::Rect closed;
  };
  const Stats& stats() const { return stats_; }

 private:
  // On the grid the shadows are drawn on; `dirty` gets the cells of core_ that changed.
  void update_core(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector3f& source, cv::Rect& dirty);
  void redraw_all(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector3f& source);
  // Redraws the changed columns; false (nothing done) when too many changed.
  bool redraw_changed(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector3f& source, cv::Rect& dirty);

  SightConfig cfg_;
  bool valid_ = false;
  surface::TableGrid grid_;  // of the core
  Eigen::Vector3f source_ = Eigen::Vector3f::Zero();
  cv::Mat1f height_;  // the core's last map
  cv::Mat1i count_;   // shadows covering each cell
  cv::Mat1b marks_;   // 255 where count_ > 0 (before the columns are cleared)
  cv::Mat1b core_;    // the mask on the core's grid
  int tall_ = 0;      // columns of the core's last map at least min_height tall
  Stats stats_;
  // cell_factor > 1: the fine map's last heights, the coarse heights, the mask spread back.
  surface::TableGrid grid_fine_;
  cv::Mat1f fine_height_, coarse_height_;
  cv::Mat1b out_;
};

// Table cells the projector cannot light at all: those whose four corners (on the table, z = 0)
// do not all project inside the projector's image (255 = outside). Depends on the calibration
// only (compute it once). The projector's reach is the rest, less its shadow (hidden_from or
// HiddenMask from its centre): the layout takes both as obstacles and P = 255.
cv::Mat1b outside_projector(const surface::TableGrid& grid, const CameraModel& projector, const Pose& T_table_projector);

// Ray march from the table point q (z = 0) to `source` through the height map, in quarter-cell
// steps: false when a column on the way reaches the ray. The reference for hidden_from.
bool visible_from(const surface::TableGrid& grid, const cv::Mat1f& height, const Eigen::Vector2f& q,
                  const Eigen::Vector3f& source, const SightConfig& cfg = {});

// The sides of an object an element can dock to, as its viewer sees them.
enum class DockSide { none, left, right, front, back };
const char* to_string(DockSide d);
// Throws InputError listing the names for an unknown one ("" and "none" are DockSide::none).
DockSide dock_side_from_string(const std::string& name);
// The unit direction (table frame) from an object at `at` to its `side` as seen from `eye`: front
// is towards the eye, back away, right and left as the viewer looking at the object has them.
// Zero for DockSide::none.
Eigen::Vector2f dock_direction(DockSide side, const Eigen::Vector2f& at, const Eigen::Vector3f& eye);

// The angle α (layout/element.hpp) at which an element at `at` reads upright for a viewer at `eye`:
// its bottom edge towards the viewer (0 for a viewer due south).
float facing_towards(const Eigen::Vector2f& at, const Eigen::Vector3f& eye);

}  // namespace flowput::layout
