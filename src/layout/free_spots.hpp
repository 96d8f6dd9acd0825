#pragma once
// The free-spot scan of the layout optimiser (internal to the layout module): where on the map
// near its anchor an element could start, before NLopt refines the best few (nlopt_refine.hpp).
//
// A grid of candidate centres within search_radius of the anchor, each scored in
// O(1) by its axis-aligned box at the element's preferred scale and facing angle (integral
// images), overlaps with placed elements tested exactly. Returns up to `count` starts, the best
// first, at least 2.5 steps apart.
//
// The scan's map part (box sums, c_pos, obstacle and off-map cells) depends only on the element
// and its scale, not on which elements are already placed: it is computed once per element and
// scale in an update() (SpotScan, kept in Problem::spots) and reused by every order and the
// shrink retry. Only the overlap with the placed elements depends on the order, and it is tested
// lazily, walking the candidates from the best map score down until `count` starts are found.
// The result is the same as scoring every candidate with its overlap penalty and sorting: a
// candidate clear of obstacles and the map's edge and not overlapping a placed element scores
// below the penalty, every other one above it. The disc is scanned in two parts: its inner 5/6
// first, the rest only when the walk does not find its starts below the lower bound that c_pos
// puts on every candidate farther out — so again the same starts as the whole disc.
#include <Eigen/Core>
#include <vector>

#include "layout/objective.hpp"

namespace flowput::layout::detail {

struct SpotScan {
  struct Cand {
    double score;  // map score: w_P·c_P(box) + w_pos·c_pos + visibility_weight·c_vis(box), plus the penalty when blocked
    Eigen::Vector2f c;
    int order;     // position in the full raster scan of the disc (ties)
    bool blocked;  // on an obstacle, off the map, or hidden from its viewer beyond CostConfig::max_hidden
  };
  float s = -1;                // scale the scan was made at (-1: not yet)
  float step = 0;
  int n = 0;                   // the disc: i² + j² <= n² grid steps
  int scanned = -1;            // candidates with i² + j² <= scanned² are in (scanned = n: all)
  double unscanned_bound = 0;  // no candidate not yet scanned scores below this
  std::vector<Cand> cands;     // the free ones (clear of obstacles and on the map), sorted by (score, order) in [0, sorted)
  std::vector<Cand> blocked;   // the others (their score includes the penalty: all after every free one)
  size_t sorted = 0;
  // Per scan column / row (index k + n): box bounds, clamped bounds, centres, offsets from the anchor.
  std::vector<int> c0s, c1s, cc0s, cc1s, r0s, r1s, rr0s, rr1s, row_start;
  std::vector<float> xs, ys, dxs, dys;
  bool complete() const { return scanned >= n; }
};
struct SpotCache {
  std::vector<SpotScan> scans;  // one per scale asked for (the preferred scale, s_min)
};

// Up to `count` starts for p's element at scale s (at its facing angle, clamped to its bounds),
// the best first, at least 2.5 scan steps apart: candidate centres within search_radius of the
// anchor (metres) every max(search_step, a quarter of the element's shorter side, one cell).
// Uses and fills p.spots (when not null); sets *p.contested when the best spot on the map alone
// is taken by a placed element.
std::vector<ElementPose> free_spots(const Problem& p, float s, float search_radius, float search_step, int count);

}  // namespace flowput::layout::detail
