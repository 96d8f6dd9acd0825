#pragma once
// Element placement (§5.2): minimise Σ_e Σ_c w_{e,c} c(v_e) over every element's pose v = (x, y, s, α)
// with hard bounds on s and α, no overlaps and nothing on a tangible, with NLopt.
//
// How (docs/LAYOUT.md has the measurements behind each choice):
//  - Elements are placed one after another in priority order (higher first, ties in input
//    order); each sees the ones already placed, and pinned ones, as obstacles.
//  - Each element starts from several places: its current pose, and free spots near its anchor
//    found on a coarse grid of axis-aligned boxes summed through the integral images (O(1) each;
//    free_spots.hpp); NLopt refines the best few starts locally (nlopt_refine.hpp) on the
//    element's objective (objective.hpp); the best refined pose wins.
//  - Out of space: an element that finds no feasible place is retried at its s_min (status
//    `shrunk`), then hidden (status `hidden`, with the reason). Elements of higher priority are
//    never shrunk or hidden to make room for lower ones. Never an overlap left silently: every
//    element that is shown is feasible, or its status says why not.
//  - Stability (§8.4): an element moves to a new place only when that place is better than its
//    current one by more than `hysteresis` (cost units) — or its current one became infeasible —
//    and then moves there over a few updates (`smoothing`).
//  - Steady state: when every element already has a place (no new element, no drag) an update
//    runs one pass in priority order and refines each element from its current pose and its best
//    `steady_starts` free spots; a first layout (or one with new elements) tries `orders` orders.
//  - Time: a hard budget; when it is spent the best poses found so far are returned and the
//    result says so. For the same inputs (the same sequence of update() calls) the results are
//    identical, provided the budget was not hit (a budget depends on the machine's speed).
//
// Pure computation: no threads, files or network. Thread safety: one Layout per thread. NLopt's
// stochastic algorithms draw from one process-wide generator, which update() seeds at each call
// (nlopt_srand) — do not run two Layouts with such algorithms concurrently.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "layout/costs.hpp"
#include "layout/element.hpp"

namespace flowput::layout {

enum class Algorithm {
  praxis,            // NLopt LN_PRAXIS as the paper; bounds by NLopt returning +Inf outside them
  praxis_reparam,    // LN_PRAXIS on unbounded variables: s and α through a sine map into their bounds
  bobyqa,            // LN_BOBYQA (bounded)
  cobyla,            // LN_COBYLA (bounded)
  neldermead,        // LN_NELDERMEAD (bounded)
  sbplx,             // LN_SBPLX (bounded)
};
const char* to_string(Algorithm a);
std::optional<Algorithm> algorithm_from_string(const std::string& name);

enum class Strategy {
  sequential,        // one element at a time in priority order (4-dimensional problems)
  joint,             // sequential first, then all free elements refined together (4N dimensions)
};

struct LayoutConfig {
  Algorithm algorithm = Algorithm::sbplx;   // chosen on bench/layout measurements (docs/LAYOUT.md)
  Strategy strategy = Strategy::sequential; // chosen on the same measurements
  double time_budget_ms = 5.0;      // milliseconds: hard limit for one update(); best-so-far when spent
  int evals_per_start = 40;         // NLopt evaluations for one local refinement
  int starts = 3;                   // local refinements per element (free spots + current pose)
  double refine_margin = 0.01;      // cost units: a further start beginning more than this above the best refined one is not refined (not in the steady state)
  int steady_starts = 1;            // free spots refined per element in the steady state (besides its current pose)
  int orders = 2;                   // sequential passes in different orders (1 priority; 2 + reversed ties; 3 + largest first); best wins
  bool reorder_only_when_contested = true;  // further orders only when the first pass was contested (an element's best free spot taken by another, a line crossing, one shrunk or hidden)
                                    //   (steady state: 1 — see layout.hpp "Steady state")
  bool free_spot_starts = true;     // false: start only from the current pose or the anchor (as the paper)
  int joint_evals = 400;            // evaluations of the joint refinement (Strategy::joint)
  float search_radius = 0.25f;      // metres around the anchor in which free spots are sought
  float search_step = 0.01f;        // metres between free-spot candidates
  double hysteresis = 0.03;         // cost units: a new place must be this much better to move there
  float min_move = 0.002f;          // metres: target changes smaller than this (and < 1°, 1 % scale) are ignored
  double smoothing = 0.35;          // 0..1: share of the remaining way an element moves per update (1 = jump)
  float snap_distance = 0.0005f;    // metres: closer than this to its target, an element snaps onto it
  double bad_surface_p = 200;       // P units: an element whose mean P is above this is flagged
  std::uint32_t seed = 1;           // for NLopt's random steps (PRAXIS)
  // Lasting cover (BodyCover): an element with at least cover_share of its area under the body
  // mask for cover_hold_s moves out from under it; a shorter pass of the hand does not move it.
  double cover_hold_s = 1.0;        // seconds
  double cover_share = 0.1;         // share of the element's area (8 × 8 points)
  CostConfig costs;
};

enum class ElementStatus {
  placed,     // feasible, at its optimised pose
  shrunk,     // feasible only at s_min: placed there
  pinned,     // pinned: left where it was
  hidden,     // no feasible place even at s_min: not shown (reason says why)
  rejected,   // cannot be shown at all (larger than the map at s_min; reason says so)
};
const char* to_string(ElementStatus s);

struct PlacedElement {
  std::string id;
  ElementStatus status = ElementStatus::placed;
  std::string reason;           // for hidden / rejected / bad surface: why
  ElementPose pose;             // where it is shown now (smoothed)
  ElementPose target;           // where it is going (= pose once it arrived)
  ElementCosts costs;           // of `pose`, with crossings and overlap against the other shown elements
  bool on_bad_surface = false;  // mean P above LayoutConfig::bad_surface_p
  bool moved = false;           // target changed in this update
  bool visible() const { return status != ElementStatus::hidden && status != ElementStatus::rejected; }
};

enum class LayoutStatus {
  ok,               // every element shown, feasible, on good surface
  some_hidden,      // some elements hidden or rejected (see their status)
  no_good_surface,  // every shown element lies on bad surface (e.g. a map unusable everywhere): least bad placement
  infeasible,       // an overlap or obstacle remains in the shown poses (only when the budget ran out)
};
const char* to_string(LayoutStatus s);

struct LayoutResult {
  LayoutStatus status = LayoutStatus::ok;
  std::string message;
  std::vector<PlacedElement> elements;  // in input order
  double total_cost = 0;                // Σ weighted costs of the visible elements' shown poses
  bool budget_exhausted = false;
  int evaluations = 0;                  // cost evaluations the optimiser asked for in this update (a pose asked again within one element's optimisation is answered from a small cache)
  double time_ms = 0;
  const PlacedElement* find(const std::string& id) const;
};

// The table under a present hand or arm (non-zero cells of the grid; empty = none) at time_s, for
// the lasting-cover rule (LayoutConfig::cover_hold_s).
struct BodyCover {
  cv::Mat1b mask;
  double time_s = 0;  // seconds, any monotonic clock (the frames' time)
};

namespace detail {
// What a Layout keeps per element between updates (its state; internal).
struct ElementState {
  ElementPose pose, target;
  bool has_pose = false;
  std::optional<Eigen::Vector2f> dragged_anchor;
  bool just_dragged = false;
  std::optional<double> covered_since;  // BodyCover::time_s since when it has been under the body
  std::optional<ElementPose> left_from; // where it was when a lasting cover made it leave (while the body covers that)
  cv::Mat1b left_cover;                 // the body's cover at that moment: kept off while the body covers left_from
};
}  // namespace detail

class Layout {
 public:
  explicit Layout(LayoutConfig config = {});

  // One layout step on the current map. Elements are identified by id across calls (the state:
  // their current and target poses). Throws InputError for bad elements (naming the element and
  // field: non-positive size, s_min > s_max, α_min > α_max, non-finite numbers, duplicate ids).
  LayoutResult update(const CostMap& map, const std::vector<Element>& elements);
  // The same with the body's cover now: an element covered for cover_hold_s or longer is placed
  // with the cover as an obstacle (it moves out; its reason says so) and, while the body covers
  // the place it left, keeps off the cover as it was when it left (not off the moving hand: a
  // hand reaching for it where it went does not chase it on); one covered for less is laid out
  // as without the cover. Throws InputError for a mask of another size.
  LayoutResult update(const CostMap& map, const std::vector<Element>& elements, const BodyCover& cover);

  // A drag by hand (§9.4): the element's anchor becomes `to` and it is shown there at once (no
  // hysteresis, no smoothing); later updates keep it near there. Unknown ids are ignored.
  void drag(const std::string& id, const Eigen::Vector2f& to);
  void reset();  // forget every element's state
  const LayoutConfig& config() const { return config_; }

 private:
  using State = detail::ElementState;
  LayoutConfig config_;
  std::vector<std::pair<std::string, State>> state_;  // small: linear lookup, deterministic order
  State* find_state(const std::string& id);
  // The state of each element (new ids get a fresh one, ids no longer present are forgotten);
  // dragged elements' anchors replaced by where they were dragged to.
  std::vector<State*> bind_states(std::vector<Element>& elements);
};

// A fresh Layout's first update: the optimum for one map, without history.
LayoutResult place(const CostMap& map, const std::vector<Element>& elements, const LayoutConfig& config = {});

// Total cost of a set of poses as the layout scores it (weighted costs + crossings + a penalty for
// infeasibility), for benchmarks that compare against exhaustive search.
double total_cost(const CostMap& map, const std::vector<Element>& elements, const std::vector<ElementPose>& poses,
                  const CostConfig& cfg, bool* feasible = nullptr);

}  // namespace flowput::layout
