// Layout::update and its stages, in the order update() calls them (bind states, lasting cover,
// priority order, candidate orders, passes, smoothing, final costs), with one element's
// optimisation over its starts. The objective, the free-spot scan and the NLopt adapter are
// their own files (objective.hpp, free_spots.hpp, nlopt_refine.hpp).
#include "layout/layout.hpp"

#include <nlopt.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>

#include "core/angles.hpp"
#include "core/error.hpp"
#include "layout/free_spots.hpp"
#include "layout/nlopt_refine.hpp"
#include "layout/objective.hpp"

namespace flowput::layout {

using namespace detail;

const char* to_string(Algorithm a) {
  switch (a) {
    case Algorithm::praxis: return "praxis";
    case Algorithm::praxis_reparam: return "praxis_reparam";
    case Algorithm::bobyqa: return "bobyqa";
    case Algorithm::cobyla: return "cobyla";
    case Algorithm::neldermead: return "neldermead";
    case Algorithm::sbplx: return "sbplx";
  }
  return "?";
}

std::optional<Algorithm> algorithm_from_string(const std::string& name) {
  for (Algorithm a : {Algorithm::praxis, Algorithm::praxis_reparam, Algorithm::bobyqa, Algorithm::cobyla,
                      Algorithm::neldermead, Algorithm::sbplx})
    if (name == to_string(a)) return a;
  return std::nullopt;
}

const char* to_string(ElementStatus s) {
  switch (s) {
    case ElementStatus::placed: return "placed";
    case ElementStatus::shrunk: return "shrunk";
    case ElementStatus::pinned: return "pinned";
    case ElementStatus::hidden: return "hidden";
    case ElementStatus::rejected: return "rejected";
  }
  return "?";
}

const char* to_string(LayoutStatus s) {
  switch (s) {
    case LayoutStatus::ok: return "ok";
    case LayoutStatus::some_hidden: return "some_hidden";
    case LayoutStatus::no_good_surface: return "no_good_surface";
    case LayoutStatus::infeasible: return "infeasible";
  }
  return "?";
}

const PlacedElement* LayoutResult::find(const std::string& id) const {
  for (const auto& e : elements)
    if (e.id == id) return &e;
  return nullptr;
}

namespace {

using State = detail::ElementState;

void validate(const std::vector<Element>& elements) {
  for (size_t i = 0; i < elements.size(); ++i) {
    const Element& e = elements[i];
    const std::string where = "element '" + e.id + "' (#" + std::to_string(i) + ")";
    if (e.id.empty()) throw InputError("element #" + std::to_string(i), "id is empty");
    for (size_t j = 0; j < i; ++j)
      if (elements[j].id == e.id) throw InputError(where, "duplicate id");
    const float nums[] = {e.width, e.height, e.anchor.x(), e.anchor.y(), e.preferred_scale, e.s_min, e.s_max,
                          e.alpha_min, e.alpha_max, e.facing, e.w_P, e.w_pos, e.w_angle, e.w_scale, e.w_stability,
                          e.dock_dir.x(), e.dock_dir.y(), e.dock_reach, e.touch.x(), e.touch.y()};
    for (float v : nums)
      if (!std::isfinite(v)) throw InputError(where, "a number is not finite");
    if (e.width <= 0 || e.height <= 0) throw InputError(where, "width and height must be > 0 (metres)");
    if (e.s_min <= 0 || e.s_min > e.s_max) throw InputError(where, "needs 0 < s_min <= s_max");
    if (e.preferred_scale < e.s_min || e.preferred_scale > e.s_max)
      throw InputError(where, "preferred_scale must lie in [s_min, s_max]");
    if (e.alpha_min > e.alpha_max) throw InputError(where, "needs alpha_min <= alpha_max");
    if (e.w_P < 0 || e.w_pos < 0 || e.w_angle < 0 || e.w_scale < 0 || e.w_stability < 0)
      throw InputError(where, "weights must be >= 0");
    if (e.dock_dir.squaredNorm() > 0 && std::abs(e.dock_dir.norm() - 1.0f) > 1e-3f)
      throw InputError(where, "dock_dir must be a unit vector (or zero: not docked)");
    if (e.dock_reach < 0) throw InputError(where, "dock_reach must be >= 0 (metres)");
  }
}

// Why an element cannot be shown at all, or "" when it can: larger than the map at s_min at
// every allowed angle.
std::string too_large(const Element& e, const surface::TableGrid& g) {
  std::vector<float> angles{e.alpha_min, e.alpha_max};
  for (int k = -8; k <= 8; ++k)
    if (k * kPiD / 2 >= e.alpha_min && k * kPiD / 2 <= e.alpha_max) angles.push_back(static_cast<float>(k * kPiD / 2));
  for (int k = 0; k <= 32; ++k) angles.push_back(e.alpha_min + (e.alpha_max - e.alpha_min) * static_cast<float>(k) / 32);
  const float W = g.x_max() - g.x_min, H = g.y_max() - g.y_min;
  for (float a : angles) {
    const float w = e.width * e.s_min, h = e.height * e.s_min;
    const float bx = w * std::abs(std::cos(a)) + h * std::abs(std::sin(a)), by = w * std::abs(std::sin(a)) + h * std::abs(std::cos(a));
    if (bx <= W && by <= H) return "";
  }
  char buf[200];
  std::snprintf(buf, sizeof buf, "larger than the table map at s_min: %.3f x %.3f m against %.3f x %.3f m",
                static_cast<double>(e.width * e.s_min), static_cast<double>(e.height * e.s_min), static_cast<double>(W),
                static_cast<double>(H));
  return buf;
}

// The best pose for one element given the placed ones: local refinements from the current pose
// and from free spots.
std::pair<ElementPose, Scored> optimise_element(const Problem& p_in, const std::optional<ElementPose>& current,
                                                const LayoutConfig& cfg, bool steady) {
  EvalMemo memo;
  Problem p = p_in;
  p.memo = &memo;
  const Element& e = *p.e;
  const float s0 = p.fixed_s ? p.s_fixed : e.preferred_scale;
  std::vector<ElementPose> starts;
  if (current) starts.push_back(*current);
  if (cfg.free_spot_starts)
    for (const ElementPose& v : free_spots(p, s0, cfg.search_radius, cfg.search_step, cfg.starts)) starts.push_back(v);
  if (starts.empty()) starts.push_back({e.anchor.x(), e.anchor.y(), s0, std::clamp(e.facing, e.alpha_min, e.alpha_max)});
  // Refine the best `starts` of them (by their score at the start).
  std::vector<std::pair<double, ElementPose>> scored;
  for (const ElementPose& v : starts) {
    ++*p.evals;
    scored.push_back({evaluate(p, v).f, v});
  }
  std::stable_sort(scored.begin(), scored.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::pair<ElementPose, Scored> best{scored.front().second, evaluate(p, scored.front().second)};
  // Steady state with a still feasible current place: the current place is only compared with
  // the free spots (refined when they start less than `hysteresis` worse than it): the element
  // would not move for a smaller gain anyway. Otherwise the best `starts` starts are refined.
  bool light = false;
  if (steady && current) {
    const Scored now = evaluate(p, *current);
    light = now.feasible;
  }
  const double f_current = current ? evaluate(p, *current).f : std::numeric_limits<double>::infinity();
  const size_t n = light ? scored.size() : std::min<size_t>(scored.size(), static_cast<size_t>(std::max(1, cfg.starts)));
  for (size_t i = 0; i < n; ++i) {
    if (*p.out_of_time) break;
    if (light && (scored[i].second.centre() == current->centre() || scored[i].first > f_current + cfg.hysteresis * e.w_stability)) continue;
    // A further start that begins more than refine_margin worse than the best refined so far
    // is not refined (the first one always is).
    if (!light && i > 0 && best.second.feasible && scored[i].first > best.second.f + cfg.refine_margin) continue;
    auto r = refine(p, scored[i].second, cfg.algorithm, cfg.evals_per_start);
    if (r.second.f < best.second.f) best = r;
  }
  return best;
}

bool close(const ElementPose& a, const ElementPose& b, float min_move) {
  return (a.centre() - b.centre()).norm() < min_move && std::abs(a.alpha - b.alpha) < static_cast<float>(kPiD / 180) &&
         std::abs(a.s - b.s) < 0.01f;
}

// ---- Layout::update's stages ----

void check_cover(const CostMap& map, const BodyCover& cover) {
  if (!cover.mask.empty() && (cover.mask.rows != map.grid().rows || cover.mask.cols != map.grid().cols))
    throw InputError("body cover", "the mask must be the grid's size, " + std::to_string(map.grid().rows) + " x " +
                                       std::to_string(map.grid().cols));
}

// The share of an element's rectangle (8 × 8 points) on non-zero cells of `mask`.
double share_on(const surface::TableGrid& g, const cv::Mat1b& mask, const Element& e, const ElementPose& v) {
  const auto c = element_rect(e, v).corners();
  const Eigen::Vector2f o = c[0], ex = c[1] - c[0], ey = c[3] - c[0];
  int on = 0;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) {
      const Eigen::Vector2f q = g.to_cell(o + (i + 0.5f) / 8 * ex + (j + 0.5f) / 8 * ey);
      const int x = static_cast<int>(std::floor(q.x())), y = static_cast<int>(std::floor(q.y()));
      on += x >= 0 && y >= 0 && x < g.cols && y < g.rows && mask(y, x) != 0;
    }
  return on / 64.0;
}

// Lasting cover: per element, the body cover it must keep off now (null: none). An element
// under the body mask for cover_hold_s or longer leaves from under the cover of this moment; a
// shorter pass of the hand changes nothing. One that left keeps off the cover as it was when it
// left, while the body still covers the place it left: the cover at that moment, not the moving
// hand's, or a hand reaching for it where it went would chase it on. Updates the states' cover
// times.
std::vector<const cv::Mat1b*> leaving(const CostMap& map, const std::vector<Element>& elements, const std::vector<State*>& states,
                                      const BodyCover& cover, const LayoutConfig& config) {
  std::vector<const cv::Mat1b*> away_from(elements.size(), nullptr);
  for (size_t i = 0; i < elements.size(); ++i) {
    State& st = *states[i];
    const bool usable = !cover.mask.empty() && st.has_pose && !elements[i].pinned;
    if (usable && st.left_from && share_on(map.grid(), cover.mask, elements[i], *st.left_from) >= config.cover_share) {
      away_from[i] = &st.left_cover;
      continue;
    }
    st.left_from.reset();
    st.left_cover.release();
    const bool under = usable && share_on(map.grid(), cover.mask, elements[i], st.pose) >= config.cover_share;
    if (!under) {
      st.covered_since.reset();
      continue;
    }
    if (!st.covered_since) st.covered_since = cover.time_s;
    if (cover.time_s - *st.covered_since >= config.cover_hold_s) {
      away_from[i] = &cover.mask;
      st.left_from = st.pose;
      st.left_cover = cover.mask.clone();
      st.covered_since.reset();
    }
  }
  return away_from;
}

bool pinned_in_place(const Element& e, const State& st) { return e.pinned && st.has_pose; }

// Pinned first (they are obstacles for all), then priority, then input order.
std::vector<size_t> priority_order(const std::vector<Element>& elements, const std::vector<State*>& states) {
  std::vector<size_t> order(elements.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    const bool pa = pinned_in_place(elements[a], *states[a]), pb = pinned_in_place(elements[b], *states[b]);
    if (pa != pb) return pa;
    return elements[a].priority > elements[b].priority;
  });
  return order;
}

// Orders to try (LayoutConfig::orders): priority order; then, within equal priority, reversed;
// then largest first. Each order once.
std::vector<std::vector<size_t>> candidate_orders(const std::vector<size_t>& order, const std::vector<Element>& elements,
                                                  const std::vector<State*>& states, int n_orders) {
  std::vector<std::vector<size_t>> orders{order};
  if (n_orders >= 2) {
    std::vector<size_t> rev = order;
    for (size_t i = 0; i < rev.size();) {
      size_t j = i;
      while (j < rev.size() && elements[rev[j]].priority == elements[rev[i]].priority &&
             pinned_in_place(elements[rev[j]], *states[rev[j]]) == pinned_in_place(elements[rev[i]], *states[rev[i]]))
        ++j;
      std::reverse(rev.begin() + static_cast<std::ptrdiff_t>(i), rev.begin() + static_cast<std::ptrdiff_t>(j));
      i = j;
    }
    if (rev != order) orders.push_back(rev);
  }
  if (n_orders >= 3) {
    std::vector<size_t> big = order;
    std::stable_sort(big.begin(), big.end(), [&](size_t a, size_t b) {
      const bool pa = pinned_in_place(elements[a], *states[a]), pb = pinned_in_place(elements[b], *states[b]);
      if (pa != pb) return pa;
      if (elements[a].priority != elements[b].priority) return elements[a].priority > elements[b].priority;
      return elements[a].width * elements[a].height > elements[b].width * elements[b].height;
    });
    if (std::find(orders.begin(), orders.end(), big) == orders.end()) orders.push_back(big);
  }
  return orders;
}

// What every sequential pass of one update shares: the inputs, the budget, the flags the passes
// raise, and the map-only work (free-spot scans, map-only pose costs), which does not depend on
// the order and is kept for all passes. Not copyable: the Problems point into it.
struct Pass {
  const CostMap* map = nullptr;
  std::vector<CostMap> covered_maps;   // the map with a lasting body cover as an obstacle, one per cover kept off
  const std::vector<Element>* elements = nullptr;
  std::vector<int> covered_map_of;     // per element: its index in covered_maps (−1: none)
  std::vector<Eigen::Vector2f> anchors;  // every element's anchor
  double penalty = 0;                  // cost units: the infeasibility penalty, above any feasible cost
  Clock::time_point deadline;
  bool steady = false;                 // every element has a place, none new, dragged or leaving
  LayoutConfig cfg;                    // the update's config; in the steady state starts = steady_starts
  int* evaluations = nullptr;          // LayoutResult::evaluations
  bool out_of_time = false;
  bool contested = false;  // did a pass see an element lose its best free spot to another, cross a line or run out of space?
  std::vector<SpotCache> spot_caches;         // free-spot scans, shared by the passes
  std::vector<SpotCache> spare_caches;        // an element's scans on the map with its lasting cover lifted
  std::vector<PoseCostCache> pose_caches, spare_pose_caches;  // likewise, the map-only costs

  Pass(const Pass&) = delete;
  Pass& operator=(const Pass&) = delete;
  Pass(const CostMap& m, const std::vector<Element>& es, const std::vector<const cv::Mat1b*>& away_from,
       const LayoutConfig& config, Clock::time_point deadline_, int* evals)
      : map(&m), elements(&es), covered_map_of(es.size(), -1), deadline(deadline_), cfg(config),
        evaluations(evals), spot_caches(es.size()), spare_caches(es.size()), pose_caches(es.size()), spare_pose_caches(es.size()) {
    // One covered map per distinct cover (the elements leaving now share this moment's).
    std::vector<const cv::Mat1b*> covers;
    for (size_t i = 0; i < es.size(); ++i) {
      if (!away_from[i]) continue;
      const auto it = std::find(covers.begin(), covers.end(), away_from[i]);
      covered_map_of[i] = static_cast<int>(it - covers.begin());
      if (it == covers.end()) {
        covers.push_back(away_from[i]);
        covered_maps.push_back(m.with_obstacles(*away_from[i]));
      }
    }
    for (const Element& e : es) anchors.push_back(e.anchor);
    double weight_sum = 0;
    for (const Element& e : es) weight_sum = std::max(weight_sum, static_cast<double>(e.w_P + e.w_pos + e.w_angle + e.w_scale));
    penalty = 2 * weight_sum + cfg.costs.crossing_weight * static_cast<double>(es.size()) + 10;
  }
  bool any_leave() const { return !covered_maps.empty(); }
  bool leaves(size_t idx) const { return covered_map_of[idx] >= 0; }  // keeping off a lasting cover (leaving())

  // Element idx's problem against `placed`: on the covered map when it leaves (its scans kept
  // apart from the other elements').
  Problem problem(size_t idx, const std::vector<Shown>& placed) {
    Problem p;
    p.map = leaves(idx) ? &covered_maps[static_cast<size_t>(covered_map_of[idx])] : map;
    p.e = &(*elements)[idx];
    p.cfg = &cfg.costs;
    p.placed = &placed;
    p.anchors = &anchors;
    p.penalty = penalty;
    p.deadline = deadline;
    p.evals = evaluations;
    p.out_of_time = &out_of_time;
    p.contested = &contested;
    p.spots = &spot_caches[idx];
    p.pose_costs = steady ? nullptr : &pose_caches[idx];  // the steady state has one order: nothing to share
    return p;
  }
};

// The best pose for element idx: optimised (off the body first when it must leave; where that
// finds no place, as usual), then, when out of space, retried at s_min. Sets the status and the
// reason; p ends on the map that was used.
std::pair<ElementPose, Scored> best_place(Pass& pass, size_t idx, Problem& p, const std::optional<ElementPose>& current,
                                          PlacedElement& out) {
  const Element& e = *p.e;
  auto best = optimise_element(p, current, pass.cfg, pass.steady);
  if (pass.leaves(idx) && !best.second.feasible) {  // no place off the body: it stays (the usual rules)
    p.map = pass.map;
    p.spots = &pass.spare_caches[idx];
    p.pose_costs = pass.steady ? nullptr : &pass.spare_pose_caches[idx];
    best = optimise_element(p, current, pass.cfg, pass.steady);
  } else if (pass.leaves(idx)) {
    out.reason = "moved from under a lasting hand or arm";
  }
  if (best.second.costs.crossings > 0) pass.contested = true;  // its line crosses an earlier one's
  out.status = e.pinned ? ElementStatus::pinned : ElementStatus::placed;
  if (!best.second.feasible && !pass.out_of_time) {
    pass.contested = true;
    // Out of space: retry at s_min, then hide (§ "running out of space" in layout.hpp).
    Problem ps = p;
    ps.fixed_s = true;
    ps.s_fixed = e.s_min;
    std::optional<ElementPose> cur_small;
    if (current) cur_small = ElementPose{current->x, current->y, e.s_min, current->alpha};
    auto small = optimise_element(ps, cur_small, pass.cfg, pass.steady);
    if (small.second.feasible) {
      best = small;
      if (!e.pinned) out.status = ElementStatus::shrunk;
    }
  }
  return best;
}

// Hysteresis (§8.4) and a drag: does the element move to `best`, and its state after the update.
void settle(Pass& pass, const Problem& p, std::pair<ElementPose, Scored> best, const std::optional<ElementPose>& current,
            State& st, PlacedElement& out) {
  const Element& e = *p.e;
  // Stay unless the new place is clearly better or the current one is lost.
  bool move = true;
  if (current && !st.just_dragged) {
    ++*pass.evaluations;
    const Scored now = evaluate(p, *current);
    if (now.feasible && (now.f <= best.second.f + pass.cfg.hysteresis * e.w_stability || close(*current, best.first, pass.cfg.min_move)))
      move = false;
  }
  if (st.just_dragged) {
    // The drag put it at its new anchor; only the angle and scale come from the optimiser
    // unless that spot is not feasible.
    ElementPose there{st.target.x, st.target.y, best.first.s, best.first.alpha};
    if (evaluate(p, there).feasible) best.first = there;
  }
  if (move || !st.has_pose) {
    out.moved = !st.has_pose || !close(st.target, best.first, 1e-6f);
    st.target = best.first;
    if (!st.has_pose) st.pose = st.target;  // appears at once where it belongs
  }
  if (st.just_dragged) st.pose = st.target;
  st.has_pose = true;
  st.just_dragged = false;
}

// Element idx's turn in a pass, against the elements placed before it: its status, reason and
// target. Returns the map it was placed on, nullptr when it is not shown (rejected or hidden).
const CostMap* place_element(Pass& pass, size_t idx, const std::vector<Shown>& placed, State& st, PlacedElement& out) {
  const Element& e = (*pass.elements)[idx];
  out.id = e.id;
  if (std::string why = too_large(e, pass.map->grid()); !why.empty()) {
    out.status = ElementStatus::rejected;
    out.reason = why;
    st.has_pose = false;
    return nullptr;
  }
  Problem p = pass.problem(idx, placed);
  if (pinned_in_place(e, st)) {
    out.status = ElementStatus::pinned;
    st.pose = st.target;  // a pinned element stops where it was going
    return p.map;
  }
  std::optional<ElementPose> current;
  if (st.has_pose) current = st.target;
  const auto best = best_place(pass, idx, p, current, out);
  if (!best.second.feasible && !pass.out_of_time) {
    out.status = ElementStatus::hidden;
    out.reason = std::string("no free place") + (e.dock_dir.squaredNorm() > 0 ? " on its docking side" : "") +
                 (pass.map->integral_hidden(e.viewer) ? " that its viewer sees" : "") + ", even at s_min (lowest priority so far: hidden)";
    st.has_pose = false;
    return nullptr;
  }
  settle(pass, p, best, current, st, out);
  return p.map;
}

// One sequential pass in a given order, on copies of the states; returns the pass's score (the
// total cost of its targets, plus a penalty per hidden element so that hiding fewer wins).
double run_pass(Pass& pass, const std::vector<size_t>& ord, std::vector<State>& sts, std::vector<PlacedElement>& outs) {
  const std::vector<Element>& elements = *pass.elements;
  std::vector<Shown> placed;
  for (size_t idx : ord)
    if (const CostMap* on = place_element(pass, idx, placed, sts[idx], outs[idx]))
      placed.push_back(make_shown(*on, elements[idx], sts[idx].target, pass.cfg.costs));
  std::vector<Element> vis;
  std::vector<ElementPose> poses;
  double score = 0;
  for (size_t i = 0; i < elements.size(); ++i) {
    if (outs[i].visible()) {
      vis.push_back(elements[i]);
      poses.push_back(sts[i].target);
    } else if (outs[i].status == ElementStatus::hidden) {
      score += pass.penalty;
    }
  }
  return score + total_cost(*pass.map, vis, poses, pass.cfg.costs);
}

// The passes in the candidate orders; the one with the lowest score wins (its states are kept,
// its elements returned). Further orders only when the first pass was contested: otherwise every
// element got the best free spot it would have had alone and crossed no line, and another order
// could only repeat that.
std::vector<PlacedElement> best_pass(Pass& pass, const std::vector<std::vector<size_t>>& orders, const std::vector<State*>& states,
                                     bool reorder_only_when_contested) {
  std::vector<State> best_states;
  std::vector<PlacedElement> best_outs;
  double best_score = std::numeric_limits<double>::infinity();
  for (const auto& ord : orders) {
    if (pass.out_of_time && !best_outs.empty()) break;
    if (!best_outs.empty() && reorder_only_when_contested && !pass.contested) break;
    std::vector<State> sts;
    for (State* st : states) sts.push_back(*st);
    std::vector<PlacedElement> outs(pass.elements->size());
    const double score = run_pass(pass, ord, sts, outs);
    if (score < best_score) {
      best_score = score;
      best_states = std::move(sts);
      best_outs = std::move(outs);
    }
  }
  for (size_t i = 0; i < states.size(); ++i) *states[i] = best_states[i];
  return best_outs;
}

// Smoothing: shown poses move toward their targets; a shown pose that would overlap another
// shown element or an obstacle snaps to its (feasible) target instead.
void smooth(const Pass& pass, const std::vector<size_t>& order, const std::vector<State*>& states,
            const std::vector<PlacedElement>& outs) {
  const CostMap& map = *pass.map;
  const CostConfig& cc = pass.cfg.costs;
  std::vector<Shown> shown;
  for (size_t idx : order) {
    const Element& e = (*pass.elements)[idx];
    State& st = *states[idx];
    if (!outs[idx].visible()) continue;
    if (outs[idx].status != ElementStatus::pinned) {
      const double k = std::clamp(pass.cfg.smoothing, 0.0, 1.0);
      ElementPose next = st.pose;
      next.x += static_cast<float>(k * (st.target.x - st.pose.x));
      next.y += static_cast<float>(k * (st.target.y - st.pose.y));
      next.s += static_cast<float>(k * (st.target.s - st.pose.s));
      next.alpha += static_cast<float>(k * (st.target.alpha - st.pose.alpha));
      if ((next.centre() - st.target.centre()).norm() < pass.cfg.snap_distance && std::abs(next.alpha - st.target.alpha) < 1e-3f &&
          std::abs(next.s - st.target.s) < 1e-3f)
        next = st.target;
      if (!evaluate(scoring_problem(map, e, cc, shown, pass.anchors), next).feasible) next = st.target;
      st.pose = next;
    }
    shown.push_back(make_shown(map, e, st.pose, cc));
  }
}

// Final costs of the shown poses against all other shown elements, the total and the status.
void finish_result(const Pass& pass, const std::vector<State*>& states, LayoutResult& result) {
  const CostMap& map = *pass.map;
  const CostConfig& cc = pass.cfg.costs;
  const std::vector<Element>& elements = *pass.elements;
  bool any_infeasible = false, any_hidden = false;
  int visible = 0, bad = 0;
  for (size_t i = 0; i < elements.size(); ++i) {
    PlacedElement& out = result.elements[i];
    if (!out.visible()) {
      any_hidden = true;
      continue;
    }
    const State& st = *states[i];
    out.pose = st.pose;
    out.target = st.target;
    std::vector<Shown> others;
    for (size_t j = 0; j < elements.size(); ++j)
      if (j != i && result.elements[j].visible()) others.push_back(make_shown(map, elements[j], states[j]->pose, cc));
    const Scored s = evaluate(scoring_problem(map, elements[i], cc, others, pass.anchors), st.pose);
    out.costs = s.costs;
    out.on_bad_surface = s.costs.coverage.mean_p > pass.cfg.bad_surface_p;
    if (out.on_bad_surface && out.reason.empty()) out.reason = "on bad surface (mean P above bad_surface_p): the least bad place found";
    if (!s.feasible && out.status != ElementStatus::pinned) any_infeasible = true;
    ++visible;
    if (out.on_bad_surface) ++bad;
  }
  // The total counts a crossing of two leader lines once (each element's costs above count it).
  std::vector<Element> vis;
  std::vector<ElementPose> poses;
  for (size_t i = 0; i < elements.size(); ++i)
    if (result.elements[i].visible()) {
      vis.push_back(elements[i]);
      poses.push_back(states[i]->pose);
    }
  result.total_cost = total_cost(map, vis, poses, cc);
  result.budget_exhausted = pass.out_of_time;
  if (any_infeasible) {
    result.status = LayoutStatus::infeasible;
    result.message = "time budget spent before every element was feasible: an overlap or obstacle remains";
  } else if (visible > 0 && bad == visible) {
    result.status = LayoutStatus::no_good_surface;
    result.message = "every shown element lies on bad surface (P above bad_surface_p): least bad placement";
  } else if (any_hidden) {
    result.status = LayoutStatus::some_hidden;
    result.message = "some elements are hidden or rejected: see their status";
  }
}

}  // namespace

Layout::Layout(LayoutConfig config) : config_(config) {}

Layout::State* Layout::find_state(const std::string& id) {
  for (auto& [k, s] : state_)
    if (k == id) return &s;
  return nullptr;
}

void Layout::reset() { state_.clear(); }

void Layout::drag(const std::string& id, const Eigen::Vector2f& to) {
  State* s = find_state(id);
  if (!s) return;
  s->dragged_anchor = to;
  s->just_dragged = true;
  s->pose.x = s->target.x = to.x();
  s->pose.y = s->target.y = to.y();
}

std::vector<Layout::State*> Layout::bind_states(std::vector<Element>& elements) {
  for (Element& e : elements) {
    State* s = find_state(e.id);
    if (!s) {
      state_.push_back({e.id, State{}});
      s = &state_.back().second;
    }
    if (s->dragged_anchor) e.anchor = *s->dragged_anchor;
  }
  // Forget ids no longer present (keeps the state small and the result a function of the inputs).
  std::erase_if(state_, [&](const auto& kv) {
    return std::none_of(elements.begin(), elements.end(), [&](const Element& e) { return e.id == kv.first; });
  });
  std::vector<State*> states(elements.size());
  for (size_t i = 0; i < elements.size(); ++i) states[i] = find_state(elements[i].id);
  return states;
}

LayoutResult Layout::update(const CostMap& map, const std::vector<Element>& input) { return update(map, input, BodyCover{}); }

LayoutResult Layout::update(const CostMap& map, const std::vector<Element>& input, const BodyCover& cover) {
  const Clock::time_point t0 = Clock::now();
  check_cover(map, cover);
  validate(input);
  nlopt_srand(config_.seed);
  LayoutResult result;
  std::vector<Element> elements = input;  // with their dragged anchors
  const std::vector<State*> states = bind_states(elements);
  const Clock::time_point deadline = t0 + std::chrono::microseconds(static_cast<long long>(config_.time_budget_ms * 1000));
  Pass pass(map, elements, leaving(map, elements, states, cover, config_), config_, deadline, &result.evaluations);
  pass.steady = !pass.any_leave() && std::all_of(states.begin(), states.end(), [](const State* s) { return s->has_pose && !s->just_dragged; });
  if (pass.steady) pass.cfg.starts = std::max(1, config_.steady_starts);
  const std::vector<size_t> order = priority_order(elements, states);
  result.elements = best_pass(pass, candidate_orders(order, elements, states, pass.steady ? 1 : config_.orders), states,
                              config_.reorder_only_when_contested);
  smooth(pass, order, states, result.elements);
  finish_result(pass, states, result);
  result.time_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return result;
}

LayoutResult place(const CostMap& map, const std::vector<Element>& elements, const LayoutConfig& config) {
  LayoutConfig c = config;
  Layout l(c);
  return l.update(map, elements);
}

double total_cost(const CostMap& map, const std::vector<Element>& elements, const std::vector<ElementPose>& poses,
                  const CostConfig& cfg, bool* feasible) {
  std::vector<Eigen::Vector2f> anchors;
  for (const Element& e : elements) anchors.push_back(e.anchor);
  std::vector<Shown> placed;
  double total = 0;
  bool ok = true;
  for (size_t i = 0; i < elements.size(); ++i) {
    const Scored s = evaluate(scoring_problem(map, elements[i], cfg, placed, anchors), poses[i]);
    total += s.costs.weighted;
    ok = ok && s.feasible;
    placed.push_back(make_shown(map, elements[i], poses[i], cfg));
  }
  if (feasible) *feasible = ok;
  return total;
}

}  // namespace flowput::layout
