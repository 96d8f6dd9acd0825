#pragma once
// One element's objective inside the layout optimiser (internal to the layout module; the public
// interface is layout.hpp): the weighted costs of a pose against the elements already placed,
// with a penalty graded by how infeasible it is, and the caches that answer repeated poses.
//
// The hard constraints (overlap, obstacles, off the map, hidden from the viewer, docking) become
// `Problem::penalty` × (1 + the violated shares), larger than any feasible cost, so that an
// infeasible start finds its way out (docs/LAYOUT.md, "Hard constraints").
#include <array>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <limits>
#include <unordered_map>
#include <vector>

#include "layout/arm.hpp"
#include "layout/costs.hpp"
#include "layout/element.hpp"

namespace flowput::layout::detail {

using Clock = std::chrono::steady_clock;

// An element already placed, as the objective of the others sees it.
struct Shown {
  RotatedRect grown;  // rectangle grown by min_gap / 2
  Eigen::Vector2f anchor, centre;
  RectGeometry rect;  // not grown
  bool has_arm = false;
  ArmShape arm;       // its viewer's arm touching it (has_arm)
  float grown_radius = 0;  // half the grown rectangle's diagonal (its bounding circle)
};

// The arm of e's viewer touching e at pose v, when e is touched and the map knows its viewer.
bool element_arm(const CostMap& map, const Element& e, const ElementPose& v, const CostConfig& cc, ArmShape& arm);
Shown make_shown(const CostMap& map, const Element& e, const ElementPose& v, const CostConfig& cc);

struct SpotCache;  // free_spots.hpp: free-spot scans kept for one update
struct EvalMemo;   // below: the last few poses scored for one element against one set of placed ones

// What a pose costs on the map alone, whatever is placed (element_costs, and the element's own
// arm and its cover of the element itself), kept for one element and one map for the whole
// update: the two orders of a first layout refine from the same free spots, and the optimiser
// asks for the same poses again until the elements placed before make a difference (about half
// of a first layout's evaluations on the sight benchmark). The same values as computed afresh
// (every one is a deterministic function of the map, the element and the pose).
struct PoseCosts {
  ElementCosts costs;
  bool arm_done = false, has_arm = false, self_done = false;
  ArmShape arm;
  double self_cover = 0;  // the arm's cover of the element, square metres (self_done)
};
struct PoseCostCache {
  struct Key {
    std::uint32_t b[4];
    bool operator==(const Key& o) const { return std::memcmp(b, o.b, sizeof b) == 0; }
  };
  struct Hash {
    size_t operator()(const Key& k) const {
      std::uint64_t h = 1469598103934665603ull;
      for (std::uint32_t x : k.b) h = (h ^ x) * 1099511628211ull;
      return static_cast<size_t>(h);
    }
  };
  std::unordered_map<Key, PoseCosts, Hash> entries;
  static Key key(const ElementPose& v) {
    Key k;
    std::memcpy(&k.b[0], &v.x, 4), std::memcpy(&k.b[1], &v.y, 4), std::memcpy(&k.b[2], &v.s, 4), std::memcpy(&k.b[3], &v.alpha, 4);
    return k;
  }
};

// Everything the objective of one element needs.
struct Problem {
  const CostMap* map = nullptr;
  const Element* e = nullptr;
  const CostConfig* cfg = nullptr;
  const std::vector<Shown>* placed = nullptr;
  const std::vector<Eigen::Vector2f>* anchors = nullptr;  // every element's anchor
  double penalty = 10;
  Clock::time_point deadline;
  int* evals = nullptr;
  bool* out_of_time = nullptr;
  bool* contested = nullptr;  // set when a placed element took this one's best free spot (order matters)
  SpotCache* spots = nullptr;  // this element's free-spot scans in this update (shared by the orders)
  PoseCostCache* pose_costs = nullptr;  // this element's map-only costs in this update (shared by the orders); may be null
  EvalMemo* memo = nullptr;    // poses already scored with these placed ones (optimise_element); may be null
  // Variable mapping: which of (x, y, s, α) are free, and how they map.
  bool fixed_s = false;
  float s_fixed = 1;
  bool reparam = false;
  double x0 = 0, y0 = 0;  // reference point for the scaled x, y
};

struct Scored {
  double f = std::numeric_limits<double>::infinity();
  ElementCosts costs;
  bool feasible = false;
};

// The last few poses one element was scored at, against one unchanging set of placed elements
// and one map (the lifetime of one optimise_element call). The optimiser's search asks again for
// poses it has (each start when refined, the first point NLopt tries, the best one at the end):
// they are answered from here, the same Scored as a fresh evaluation (evaluation is deterministic).
struct EvalMemo {
  static constexpr size_t kSize = 8;
  std::array<ElementPose, kSize> pose{};
  std::array<Scored, kSize> scored{};
  size_t n = 0, next = 0;
  // The arm of the last touch point (poses that differ only in angle or scale touch the same point
  // when Element::touch is zero: the same arm).
  bool arm_valid = false;
  Eigen::Vector2f arm_touch = Eigen::Vector2f::Zero();
  ArmShape arm;
};

// A Problem for scoring only (no budget, caches or counters): for the shown poses and total_cost().
Problem scoring_problem(const CostMap& map, const Element& e, const CostConfig& cfg, const std::vector<Shown>& placed,
                        const std::vector<Eigen::Vector2f>& anchors);

// The objective at pose v: Problem::memo answers poses asked again; a fresh evaluation otherwise.
Scored evaluate(const Problem& p, const ElementPose& v);

}  // namespace flowput::layout::detail
