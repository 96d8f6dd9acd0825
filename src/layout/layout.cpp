#include "layout/layout.hpp"

#include <nlopt.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <unordered_map>

#include "core/error.hpp"
#include "layout/arm.hpp"

namespace flowput::layout {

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

using Clock = std::chrono::steady_clock;
constexpr double kPi = std::numbers::pi;

// Variable scales: one unit of the optimiser's variables is 1 cm, 0.05 of scale, 5° (so that
// the initial steps and tolerances are alike in every dimension, which PRAXIS needs).
constexpr double kUnitXY = 0.01, kUnitS = 0.05, kUnitA = 5.0 * kPi / 180.0;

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
    if (k * kPi / 2 >= e.alpha_min && k * kPi / 2 <= e.alpha_max) angles.push_back(static_cast<float>(k * kPi / 2));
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

struct Shown {
  RotatedRect grown;  // rectangle grown by min_gap / 2
  Eigen::Vector2f anchor, centre;
  RectGeometry rect;  // not grown
  bool has_arm = false;
  ArmShape arm;       // its viewer's arm touching it (has_arm)
  float grown_radius = 0;  // half the grown rectangle's diagonal (its bounding circle)
};

// The arm of e's viewer touching e at pose v, when e is touched and the map knows its viewer.
bool element_arm(const CostMap& map, const Element& e, const ElementPose& v, const CostConfig& cc, ArmShape& arm) {
  const Viewer* viewer = e.touched ? map.viewer(e.viewer) : nullptr;
  if (!viewer) return false;
  arm = arm_shape(touch_point(e, v), viewer->eye, viewer->hand, cc.arm);
  return true;
}

Shown make_shown(const CostMap& map, const Element& e, const ElementPose& v, const CostConfig& cc) {
  Shown s{element_rect(e, v, 0.5f * cc.min_gap), e.anchor, v.centre(), RectGeometry(element_rect(e, v)), false, {}};
  s.has_arm = element_arm(map, e, v, cc, s.arm);
  s.grown_radius = std::sqrt(s.grown.half_w * s.grown.half_w + s.grown.half_h * s.grown.half_h);
  return s;
}

struct SpotCache;  // below: free-spot scans kept for one update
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

// element_arm through the memo's last arm (the same ArmShape: arm_shape is a function of the touch point here).
bool memo_arm(const Problem& p, const ElementPose& v, ArmShape& arm) {
  const Viewer* viewer = p.e->touched ? p.map->viewer(p.e->viewer) : nullptr;
  if (!viewer) return false;
  const Eigen::Vector2f t = touch_point(*p.e, v);
  EvalMemo* m = p.memo;
  if (m && m->arm_valid && m->arm_touch == t) {
    arm = m->arm;
    return true;
  }
  arm = arm_shape(t, viewer->eye, viewer->hand, p.cfg->arm);
  if (m) {
    m->arm_valid = true;
    m->arm_touch = t;
    m->arm = arm;
  }
  return true;
}


// The map-only costs of pose v, through the update's cache when there is one.
PoseCosts& pose_costs(const Problem& p, const ElementPose& v, PoseCosts& local) {
  if (!p.pose_costs) {
    local.costs = element_costs(*p.map, *p.e, v, *p.cfg);
    return local;
  }
  if (p.pose_costs->entries.empty()) p.pose_costs->entries.reserve(256);  // a first layout asks ≈ 90 poses per element
  auto [it, fresh] = p.pose_costs->entries.try_emplace(PoseCostCache::key(v));
  if (fresh) it->second.costs = element_costs(*p.map, *p.e, v, *p.cfg);
  return it->second;
}

Scored score_pose(const Problem& p, const ElementPose& v) {
  Scored r;
  const Element& e = *p.e;
  PoseCosts local;
  PoseCosts& pc = pose_costs(p, v, local);
  r.costs = pc.costs;
  const RotatedRect grown = element_rect(e, v, 0.5f * p.cfg->min_gap);
  const Eigen::Vector2f c = v.centre();
  double overlap = 0;
  int crossings = 0;
  // Cheap exclusions first (each skips only what the exact test would reject anyway, with a
  // margin far above rounding): rectangles whose bounding circles are apart, leader lines whose
  // bounding boxes are apart, anchors farther than anchor_radius from this line's bounding box.
  const Eigen::Vector2f lo = e.anchor.cwiseMin(c), hi = e.anchor.cwiseMax(c);
  const float rg = std::sqrt(grown.half_w * grown.half_w + grown.half_h * grown.half_h);
  for (const Shown& s : *p.placed) {
    const float rs = s.grown_radius;
    const float rsum = 1.01f * (rg + rs) + 1e-6f;
    if ((s.grown.centre - grown.centre).squaredNorm() < rsum * rsum) overlap += overlap_area(grown, s.grown);
    const Eigen::Vector2f slo = s.anchor.cwiseMin(s.centre), shi = s.anchor.cwiseMax(s.centre);
    const bool boxes_apart = slo.x() > hi.x() + 1e-6f || shi.x() < lo.x() - 1e-6f || slo.y() > hi.y() + 1e-6f || shi.y() < lo.y() - 1e-6f;
    if (!boxes_apart && (s.anchor - e.anchor).norm() > p.cfg->anchor_radius && segments_cross(e.anchor, c, s.anchor, s.centre)) ++crossings;
  }
  const float ar = 1.01f * p.cfg->anchor_radius + 1e-6f;
  for (const Eigen::Vector2f& a : *p.anchors) {
    const float dx = std::max({lo.x() - a.x(), 0.0f, a.x() - hi.x()}), dy = std::max({lo.y() - a.y(), 0.0f, a.y() - hi.y()});
    if (dx * dx + dy * dy > ar * ar) continue;
    if ((a - e.anchor).norm() > p.cfg->anchor_radius && point_segment_distance(a, e.anchor, c) < p.cfg->anchor_radius) ++crossings;
  }
  r.costs.overlap_m2 = overlap;
  r.costs.crossings = crossings;
  r.costs.weighted += p.cfg->crossing_weight * crossings;
  // The arm when the user touches this element (its cover of the others and of itself), and the
  // others' arms over it; not for an infeasible pose (its penalty outweighs any cover).
  if (r.costs.feasible() && !pc.arm_done) {
    pc.arm_done = true;
    pc.has_arm = memo_arm(p, v, pc.arm);
  }
  const bool has_arm = r.costs.feasible() && pc.has_arm;
  const ArmShape& arm = pc.arm;
  bool any_arm = has_arm;
  for (const Shown& s : *p.placed) any_arm = any_arm || s.has_arm;
  if (any_arm && r.costs.feasible()) {
    const RectGeometry rect(element_rect(e, v));
    const double area = std::max(1e-12, 4.0 * static_cast<double>(rect.r.half_w) * rect.r.half_h);
    double others = 0;
    // Bounding boxes apart: no cover (ArmShape::cover_area's own first test, here without the call).
    auto apart = [](const Eigen::Vector2f& alo, const Eigen::Vector2f& ahi, const Eigen::Vector2f& blo, const Eigen::Vector2f& bhi) {
      return alo.x() > bhi.x() || blo.x() > ahi.x() || alo.y() > bhi.y() || blo.y() > ahi.y();
    };
    for (const Shown& s : *p.placed) {
      if (has_arm && !apart(arm.lo, arm.hi, s.rect.lo, s.rect.hi)) others += arm.cover_area(s.rect);
      if (s.has_arm && !apart(s.arm.lo, s.arm.hi, rect.lo, rect.hi)) others += s.arm.cover_area(rect);
    }
    r.costs.c_arm = std::min(1.0, others / area);
    if (has_arm && !pc.self_done) {
      pc.self_done = true;
      pc.self_cover = arm.cover_area(rect);
    }
    r.costs.c_arm_self = has_arm ? std::min(1.0, pc.self_cover / area) : 0.0;
    r.costs.weighted += p.cfg->arm_weight * (r.costs.c_arm + r.costs.c_arm_self);
  }
  r.feasible = r.costs.feasible();
  r.f = r.costs.weighted;
  if (!r.feasible) {
    const double area = std::max(1e-12, static_cast<double>(e.width * e.height * v.s * v.s));
    const double cells = std::max(1.0, r.costs.coverage.area_cells);
    r.f += p.penalty * (1.0 + r.costs.coverage.obstacle_cells / cells + r.costs.coverage.outside_fraction + overlap / area +
                        r.costs.hidden_excess + r.costs.dock_excess / 0.01);
  }
  return r;
}

bool same_pose(const ElementPose& a, const ElementPose& b) { return a.x == b.x && a.y == b.y && a.s == b.s && a.alpha == b.alpha; }

Scored evaluate(const Problem& p, const ElementPose& v) {
  EvalMemo* m = p.memo;
  if (!m) return score_pose(p, v);
  for (size_t i = 0; i < m->n; ++i)
    if (same_pose(m->pose[i], v)) return m->scored[i];
  const Scored r = score_pose(p, v);
  m->pose[m->next] = v;
  m->scored[m->next] = r;
  m->next = (m->next + 1) % EvalMemo::kSize;
  m->n = std::min(m->n + 1, EvalMemo::kSize);
  return r;
}

// Optimiser variables ↔ pose.
ElementPose to_pose(const Problem& p, const double* z) {
  const Element& e = *p.e;
  ElementPose v;
  v.x = static_cast<float>(p.x0 + z[0] * kUnitXY);
  v.y = static_cast<float>(p.y0 + z[1] * kUnitXY);
  int k = 2;
  auto map_bounded = [&](double zk, double lo, double hi, double unit) {
    if (!p.reparam) return zk * unit;
    const double mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
    if (half <= 0) return mid;
    return mid + half * std::sin(zk * unit / half);
  };
  v.s = p.fixed_s ? p.s_fixed : static_cast<float>(map_bounded(z[k++], e.s_min, e.s_max, kUnitS));
  v.alpha = static_cast<float>(map_bounded(z[k], e.alpha_min, e.alpha_max, kUnitA));
  return v;
}

void from_pose(const Problem& p, const ElementPose& v, double* z) {
  const Element& e = *p.e;
  z[0] = (v.x - p.x0) / kUnitXY;
  z[1] = (v.y - p.y0) / kUnitXY;
  int k = 2;
  auto unmap = [&](double x, double lo, double hi, double unit) {
    if (!p.reparam) return x / unit;
    const double mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
    if (half <= 0) return 0.0;
    return std::asin(std::clamp((x - mid) / half, -1.0, 1.0)) * half / unit;
  };
  if (!p.fixed_s) z[k++] = unmap(v.s, e.s_min, e.s_max, kUnitS);
  z[k] = unmap(v.alpha, e.alpha_min, e.alpha_max, kUnitA);
}

struct NloptContext {
  const Problem* p;
  nlopt_opt opt;
  ElementPose best;
  Scored best_score;
};

double nlopt_objective(unsigned n, const double* z, double* grad, void* data) {
  (void)n;
  (void)grad;  // derivative-free algorithms only
  auto* ctx = static_cast<NloptContext*>(data);
  const Problem& p = *ctx->p;
  if (Clock::now() >= p.deadline) {
    *p.out_of_time = true;
    nlopt_force_stop(ctx->opt);
  }
  ++*p.evals;
  const ElementPose v = to_pose(p, z);
  const Scored s = evaluate(p, v);
  if (s.f < ctx->best_score.f) {
    ctx->best_score = s;
    ctx->best = v;
  }
  return s.f;
}

nlopt_algorithm nlopt_id(Algorithm a) {
  switch (a) {
    case Algorithm::praxis:
    case Algorithm::praxis_reparam: return NLOPT_LN_PRAXIS;
    case Algorithm::bobyqa: return NLOPT_LN_BOBYQA;
    case Algorithm::cobyla: return NLOPT_LN_COBYLA;
    case Algorithm::neldermead: return NLOPT_LN_NELDERMEAD;
    case Algorithm::sbplx: return NLOPT_LN_SBPLX;
  }
  return NLOPT_LN_BOBYQA;
}

// Local refinement from `start`; returns the best pose seen (never worse than the start).
std::pair<ElementPose, Scored> refine(Problem p, const ElementPose& start, const LayoutConfig& cfg) {
  const Element& e = *p.e;
  p.reparam = cfg.algorithm == Algorithm::praxis_reparam;
  p.x0 = start.x;
  p.y0 = start.y;
  const unsigned n = p.fixed_s ? 3 : 4;
  double z[4], lb[4], ub[4], step[4], xtol[4];
  ElementPose s0 = start;
  s0.s = std::clamp(s0.s, e.s_min, e.s_max);
  s0.alpha = std::clamp(s0.alpha, e.alpha_min, e.alpha_max);
  from_pose(p, s0, z);
  const surface::TableGrid& g = p.map->grid();
  lb[0] = (g.x_min - p.x0) / kUnitXY;
  ub[0] = (g.x_max() - p.x0) / kUnitXY;
  lb[1] = (g.y_min - p.y0) / kUnitXY;
  ub[1] = (g.y_max() - p.y0) / kUnitXY;
  step[0] = step[1] = 1.0;  // 1 cm
  xtol[0] = xtol[1] = 0.02;  // 0.2 mm
  int k = 2;
  if (!p.fixed_s) {
    lb[k] = e.s_min / kUnitS;
    ub[k] = e.s_max / kUnitS;
    step[k] = 1.0;
    xtol[k] = 0.02;
    ++k;
  }
  lb[k] = e.alpha_min / kUnitA;
  ub[k] = e.alpha_max / kUnitA;
  step[k] = 1.0;
  xtol[k] = 0.02;
  // Degenerate bounds (s_min = s_max, α_min = α_max): give the bounded algorithms a sliver.
  for (unsigned i = 0; i < n; ++i) {
    if (ub[i] - lb[i] < 1e-6) {
      lb[i] -= 1e-6;
      ub[i] += 1e-6;
      step[i] = 1e-7;
    } else {
      step[i] = std::min(step[i], 0.25 * (ub[i] - lb[i]));
    }
  }
  nlopt_opt opt = nlopt_create(nlopt_id(cfg.algorithm), n);
  NloptContext ctx{&p, opt, s0, evaluate(p, s0)};
  ++*p.evals;
  nlopt_set_min_objective(opt, nlopt_objective, &ctx);
  if (!p.reparam) {
    nlopt_set_lower_bounds(opt, lb);
    nlopt_set_upper_bounds(opt, ub);
  }
  nlopt_set_initial_step(opt, step);
  nlopt_set_xtol_abs(opt, xtol);
  nlopt_set_ftol_abs(opt, 1e-5);
  nlopt_set_maxeval(opt, cfg.evals_per_start);
  double fmin = 0;
  nlopt_optimize(opt, z, &fmin);  // the result code does not matter: ctx keeps the best pose seen
  nlopt_destroy(opt);
  ElementPose best = ctx.best;
  best.s = std::clamp(best.s, e.s_min, e.s_max);
  best.alpha = std::clamp(best.alpha, e.alpha_min, e.alpha_max);
  if (p.fixed_s) best.s = p.s_fixed;
  return {best, evaluate(p, best)};
}

// Free spots near the anchor: a grid of candidate centres within search_radius, each scored in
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

bool cand_better(const SpotScan::Cand& x, const SpotScan::Cand& y) {
  return x.score < y.score || (x.score == y.score && x.order < y.order);
}

int disc_half_width(int j, int n) {  // the largest i with i² + j² <= n²
  int imax = 0;
  while ((imax + 1) * (imax + 1) + j * j <= n * n) ++imax;
  return imax;
}

// Adds the candidates with scanned² < i² + j² <= to² to the scan and selects the best few again.
void extend_scan(const Problem& p, SpotScan& scan, int to, int count) {
  const Element& e = *p.e;
  const int n = scan.n;
  to = std::min(to, n);
  const int from = scan.scanned;
  const cv::Mat1i& IP = p.map->integral_P();
  const cv::Mat1i& IO = p.map->integral_obstacles();
  const cv::Mat1i* IH = p.map->integral_hidden(e.viewer);  // nullptr: no viewer
  const double dnorm = p.cfg->distance_norm;
  const double max_hidden = p.cfg->max_hidden, w_vis = p.cfg->visibility_weight;
  const bool docked = e.dock_dir.squaredNorm() > 0;
  for (int j = -to; j <= to; ++j) {
    const size_t qj = static_cast<size_t>(j + n);
    const int r0 = scan.r0s[qj], r1 = scan.r1s[qj], rr0 = scan.rr0s[qj], rr1 = scan.rr1s[qj];
    const int* ip0 = IP[rr0];
    const int* ip1 = IP[rr1];
    const int* io0 = IO[rr0];
    const int* io1 = IO[rr1];
    const int* ih0 = IH ? (*IH)[rr0] : nullptr;
    const int* ih1 = IH ? (*IH)[rr1] : nullptr;
    const int imax = disc_half_width(j, to);
    const int imax_full = disc_half_width(j, n);
    const int iskip = from >= std::abs(j) ? disc_half_width(j, from) : -1;  // |i| <= iskip: scanned before
    for (int i = -imax; i <= imax; ++i) {
      if (std::abs(i) <= iskip) continue;
      const size_t qi = static_cast<size_t>(i + n);
      // CostMap::box(c0, r0, c1, r1), read directly.
      const double cells = static_cast<double>(std::max(0, scan.c1s[qi] - scan.c0s[qi])) * std::max(0, r1 - r0);
      if (cells <= 0) continue;
      const int cc0 = scan.cc0s[qi], cc1 = scan.cc1s[qi];
      const double inside = static_cast<double>(std::max(0, cc1 - cc0)) * std::max(0, rr1 - rr0);
      const double outside = cells - inside;
      double p_sum = 0, obstacle_cells = 0, hidden = 0;
      if (inside > 0) {
        p_sum = static_cast<double>(ip1[cc1] - ip0[cc1] - ip1[cc0] + ip0[cc0]);
        obstacle_cells = static_cast<double>(io1[cc1] - io0[cc1] - io1[cc0] + io0[cc0]);
        if (ih0) hidden = static_cast<double>(ih1[cc1] - ih0[cc1] - ih1[cc0] + ih0[cc0]) / cells;
      }
      p_sum += 255.0 * outside;
      const float dx = scan.dxs[qi], dy = scan.dys[qj];
      double score = e.w_P * p_sum / (255.0 * cells) +
                     e.w_pos * std::min(1.0, static_cast<double>(std::sqrt(dx * dx + dy * dy)) / dnorm) + w_vis * hidden;
      const bool blocked = obstacle_cells > 0 || outside > 0 || hidden > max_hidden ||
                           (docked && dock_excess(e, Eigen::Vector2f(scan.xs[qi], scan.ys[qj]), *p.cfg) > 0);
      if (blocked) score += p.penalty;
      const int order = scan.row_start[qj] + (i + imax_full);
      (blocked ? scan.blocked : scan.cands).push_back({score, Eigen::Vector2f(scan.xs[qi], scan.ys[qj]), order, blocked});
    }
  }
  scan.scanned = to;
  // A candidate outside the scanned disc is at least step·sqrt(to² + 1) from the anchor: its
  // c_pos alone is at least this (less a margin far above the rounding of its offset).
  scan.unscanned_bound = scan.complete() ? std::numeric_limits<double>::infinity()
                                         : e.w_pos * std::min(1.0, 0.999 * scan.step * std::sqrt(to * to + 1.0) / dnorm);
  // Only the best few are usually needed: a partial selection (more is sorted when a walk needs it).
  const size_t keep = std::min(scan.cands.size(), static_cast<size_t>(16 * std::max(1, count)));
  const auto kept = scan.cands.begin() + static_cast<std::ptrdiff_t>(keep);
  if (keep < scan.cands.size()) std::nth_element(scan.cands.begin(), kept, scan.cands.end(), cand_better);
  std::sort(scan.cands.begin(), kept, cand_better);
  scan.sorted = keep;
}

void start_scan(const Problem& p, float s, const LayoutConfig& cfg, SpotScan& scan) {
  const Element& e = *p.e;
  const surface::TableGrid& g = p.map->grid();
  const float a = std::clamp(e.facing, e.alpha_min, e.alpha_max);
  // Around the anchor, or for a docked element around its docking spot (c_pos is measured from there).
  const Eigen::Vector2f centre = e.dock_dir.squaredNorm() > 0 ? dock_target(e, {e.anchor.x(), e.anchor.y(), s, a}, *p.cfg) : e.anchor;
  const float w = e.width * s, h = e.height * s;
  const float bx = 0.5f * (w * std::abs(std::cos(a)) + h * std::abs(std::sin(a)));
  const float by = 0.5f * (w * std::abs(std::sin(a)) + h * std::abs(std::cos(a)));
  const float step = std::max({cfg.search_step, 0.25f * std::min(w, h), g.cell});
  const int n = static_cast<int>(cfg.search_radius / step);
  scan.s = s;
  scan.step = step;
  scan.n = n;
  scan.scanned = -1;
  scan.cands.clear();
  scan.blocked.clear();
  scan.cands.reserve(static_cast<size_t>((2 * n + 1) * (2 * n + 1)));
  // Box bounds per grid column and row of the scan (the same float expressions as a box per
  // candidate centre, computed once per column and row), clamped to the map, and the offsets
  // from the anchor for c_pos.
  const size_t m = static_cast<size_t>(2 * n + 1);
  for (auto* v : {&scan.c0s, &scan.c1s, &scan.cc0s, &scan.cc1s, &scan.r0s, &scan.r1s, &scan.rr0s, &scan.rr1s, &scan.row_start}) v->resize(m);
  for (auto* v : {&scan.xs, &scan.ys, &scan.dxs, &scan.dys}) v->resize(m);
  int count_before = 0;
  for (int k = -n; k <= n; ++k) {
    const size_t q = static_cast<size_t>(k + n);
    const Eigen::Vector2f c = centre + step * Eigen::Vector2f(static_cast<float>(k), static_cast<float>(k));
    const Eigen::Vector2f d = c - centre;
    scan.xs[q] = c.x();
    scan.ys[q] = c.y();
    scan.dxs[q] = d.x();
    scan.dys[q] = d.y();
    scan.c0s[q] = static_cast<int>(std::floor((c.x() - bx - g.x_min) / g.cell));
    scan.c1s[q] = static_cast<int>(std::ceil((c.x() + bx - g.x_min) / g.cell));
    scan.r0s[q] = static_cast<int>(std::floor((g.y_max() - c.y() - by) / g.cell));
    scan.r1s[q] = static_cast<int>(std::ceil((g.y_max() - c.y() + by) / g.cell));
    scan.cc0s[q] = std::clamp(scan.c0s[q], 0, g.cols);
    scan.cc1s[q] = std::clamp(scan.c1s[q], 0, g.cols);
    scan.rr0s[q] = std::clamp(scan.r0s[q], 0, g.rows);
    scan.rr1s[q] = std::clamp(scan.r1s[q], 0, g.rows);
    scan.row_start[q] = count_before;  // raster position of row k's first cell in the disc
    count_before += 2 * disc_half_width(k, n) + 1;
  }
}

std::vector<ElementPose> free_spots(const Problem& p, float s, const LayoutConfig& cfg, int count) {
  const Element& e = *p.e;
  SpotScan local;
  SpotScan* scan = &local;
  if (p.spots) {
    auto it = std::find_if(p.spots->scans.begin(), p.spots->scans.end(), [&](const SpotScan& x) { return x.s == s; });
    if (it == p.spots->scans.end()) {
      p.spots->scans.emplace_back();
      it = p.spots->scans.end() - 1;
    }
    scan = &*it;
  }
  if (scan->s != s) {
    start_scan(p, s, cfg, *scan);
    // The inner half of the disc first: the best spots are usually near the anchor, and c_pos
    // bounds the score of everything farther out (the walk below checks that bound).
    extend_scan(p, *scan, (5 * scan->n) / 6, count);
  }
  const float a = std::clamp(e.facing, e.alpha_min, e.alpha_max);
  const float w = e.width * s, h = e.height * s;
  const float step = scan->step;
  // Only placed elements that can reach the scanned disc matter (most are far away).
  const float reach = cfg.search_radius + 0.5f * std::hypot(w, h) + p.cfg->min_gap;
  struct Near {
    const Shown* sh;
    float rs;  // bounding radius
  };
  std::vector<Near> near_placed;
  for (const Shown& sh : *p.placed) {
    const float rs = std::sqrt(sh.grown.half_w * sh.grown.half_w + sh.grown.half_h * sh.grown.half_h);
    if ((sh.grown.centre - e.anchor).norm() < reach + rs) near_placed.push_back({&sh, rs});
  }
  const float hw = 0.5f * w + 0.5f * p.cfg->min_gap, hh = 0.5f * h + 0.5f * p.cfg->min_gap;
  const float rr = std::sqrt(hw * hw + hh * hh);
  auto intersects_placed = [&](const Eigen::Vector2f& c) {
    const RotatedRect r{c, hw, hh, a};
    for (const Near& nb : near_placed) {
      if ((nb.sh->grown.centre - c).squaredNorm() >= (rr + nb.rs) * (rr + nb.rs)) continue;  // bounding circles first
      if (rects_intersect(r, nb.sh->grown)) return true;
    }
    return false;
  };
  std::vector<ElementPose> out;
  // Accepts a candidate as a start unless it is near an accepted one or overlaps a placed element.
  auto offer = [&](const SpotScan::Cand& cd) {
    for (const ElementPose& o : out)
      if ((o.centre() - cd.c).norm() < 2.5f * step) return;
    const ElementPose v{cd.c.x(), cd.c.y(), s, a};
    const RotatedRect r = element_rect(e, v, 0.5f * p.cfg->min_gap);
    for (const Shown& sh : *p.placed)
      if (overlap_area(r, sh.grown) > 0) return;
    out.push_back(v);
  };
  for (;;) {
    std::vector<SpotScan::Cand>& cands = scan->cands;
    out.clear();
    // Walk the free candidates in map-score order; those overlapping a placed element score above
    // the penalty (deferred, with the blocked ones).
    std::vector<SpotScan::Cand> deferred;
    bool first_free = true, first_taken = false;
    double first_score = std::numeric_limits<double>::infinity(), last_score = 0;
    size_t ci = 0;
    for (; ci < cands.size() && static_cast<int>(out.size()) < count; ++ci) {
      if (ci == scan->sorted) {  // rarely needed: sort the rest
        std::sort(cands.begin() + static_cast<std::ptrdiff_t>(ci), cands.end(), cand_better);
        scan->sorted = cands.size();
      }
      const SpotScan::Cand& cd = cands[ci];
      if (cd.score >= scan->unscanned_bound) break;  // an unscanned candidate might come first
      const bool taken = intersects_placed(cd.c);
      if (first_free) {
        first_taken = taken;
        first_score = cd.score;
        first_free = false;
      }
      last_score = cd.score;
      if (taken) {
        deferred.push_back({cd.score + p.penalty, cd.c, cd.order, true});
        continue;
      }
      offer(cd);
    }
    // The walk is the one over the whole disc only if it found its starts (and the best free
    // spot) below the bound of everything not yet scanned; else scan the rest and walk again.
    if (!scan->complete() && !(static_cast<int>(out.size()) == count && first_score < scan->unscanned_bound &&
                               last_score < scan->unscanned_bound)) {
      extend_scan(p, *scan, scan->n, count);
      continue;
    }
    // The best place on the map alone is covered by an element placed before: order matters.
    if (first_taken && p.contested) *p.contested = true;
    if (static_cast<int>(out.size()) < count) {
      // Not enough free starts: the taken ones and the blocked ones in the order of their
      // penalised scores.
      deferred.insert(deferred.end(), scan->blocked.begin(), scan->blocked.end());
      std::sort(deferred.begin(), deferred.end(), cand_better);
      for (const SpotScan::Cand& cd : deferred) {
        if (static_cast<int>(out.size()) >= count) break;
        offer(cd);
      }
    }
    return out;
  }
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
    for (const ElementPose& v : free_spots(p, s0, cfg, cfg.starts)) starts.push_back(v);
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
    auto r = refine(p, scored[i].second, cfg);
    if (r.second.f < best.second.f) best = r;
  }
  return best;
}

bool close(const ElementPose& a, const ElementPose& b, float min_move) {
  return (a.centre() - b.centre()).norm() < min_move && std::abs(a.alpha - b.alpha) < static_cast<float>(kPi / 180) &&
         std::abs(a.s - b.s) < 0.01f;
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

LayoutResult Layout::update(const CostMap& map, const std::vector<Element>& input) { return update(map, input, BodyCover{}); }

// The share of an element's rectangle (8 × 8 points) on non-zero cells of `mask`.
static double share_on(const surface::TableGrid& g, const cv::Mat1b& mask, const Element& e, const ElementPose& v) {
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

std::vector<bool> Layout::leaving(const CostMap& map, const std::vector<Element>& elements, const std::vector<State*>& states,
                                  const BodyCover& cover) const {
  std::vector<bool> leave(elements.size(), false);
  for (size_t i = 0; i < elements.size(); ++i) {
    State& st = *states[i];
    const bool usable = !cover.mask.empty() && st.has_pose && !elements[i].pinned;
    // An element that left keeps away while the body still covers the place it left.
    if (usable && st.left_from && share_on(map.grid(), cover.mask, elements[i], *st.left_from) >= config_.cover_share) {
      leave[i] = true;
      continue;
    }
    st.left_from.reset();
    const bool under = usable && share_on(map.grid(), cover.mask, elements[i], st.pose) >= config_.cover_share;
    if (!under) {
      st.covered_since.reset();
      continue;
    }
    if (!st.covered_since) st.covered_since = cover.time_s;
    if (cover.time_s - *st.covered_since >= config_.cover_hold_s) {
      leave[i] = true;
      st.left_from = st.pose;
      st.covered_since.reset();
    }
  }
  return leave;
}

LayoutResult Layout::update(const CostMap& map, const std::vector<Element>& input, const BodyCover& cover) {
  const Clock::time_point t0 = Clock::now();
  if (!cover.mask.empty() && (cover.mask.rows != map.grid().rows || cover.mask.cols != map.grid().cols))
    throw InputError("body cover", "the mask must be the grid's size, " + std::to_string(map.grid().rows) + " x " +
                                       std::to_string(map.grid().cols));
  validate(input);
  nlopt_srand(config_.seed);
  LayoutResult result;
  result.elements.resize(input.size());
  bool out_of_time = false;
  bool contested = false;  // did a pass see an element lose its best free spot to another, cross a line or run out of space?
  const CostConfig& cc = config_.costs;

  // Elements with their dragged anchors; states for new ids.
  std::vector<Element> elements = input;
  std::vector<State*> states(elements.size());
  for (size_t i = 0; i < elements.size(); ++i) {
    State* s = find_state(elements[i].id);
    if (!s) {
      state_.push_back({elements[i].id, State{}});
      s = &state_.back().second;
    }
    if (s->dragged_anchor) elements[i].anchor = *s->dragged_anchor;
    states[i] = s;
  }
  for (size_t i = 0; i < elements.size(); ++i) states[i] = find_state(elements[i].id);  // push_back may have moved them
  // Forget ids no longer present (keeps the state small and the result a function of the inputs).
  std::erase_if(state_, [&](const auto& kv) {
    return std::none_of(elements.begin(), elements.end(), [&](const Element& e) { return e.id == kv.first; });
  });
  for (size_t i = 0; i < elements.size(); ++i) states[i] = find_state(elements[i].id);

  // Lasting cover: an element under the body mask for cover_hold_s or longer must leave it (the
  // mask is an obstacle for it in this update); a shorter pass of the hand changes nothing.
  const std::vector<bool> leave = leaving(map, elements, states, cover);
  const bool any_leave = std::find(leave.begin(), leave.end(), true) != leave.end();
  std::optional<CostMap> map_without_cover;
  if (any_leave) map_without_cover.emplace(map.with_obstacles(cover.mask));

  std::vector<Eigen::Vector2f> anchors;
  for (const Element& e : elements) anchors.push_back(e.anchor);
  double weight_sum = 0;
  for (const Element& e : elements) weight_sum = std::max(weight_sum, static_cast<double>(e.w_P + e.w_pos + e.w_angle + e.w_scale));
  const double penalty = 2 * weight_sum + cc.crossing_weight * static_cast<double>(elements.size()) + 10;

  // Order: pinned first (they are obstacles for all), then priority, then input order.
  std::vector<size_t> order(elements.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    const bool pa = elements[a].pinned && states[a]->has_pose, pb = elements[b].pinned && states[b]->has_pose;
    if (pa != pb) return pa;
    return elements[a].priority > elements[b].priority;
  });

  const Clock::time_point deadline = t0 + std::chrono::microseconds(static_cast<long long>(config_.time_budget_ms * 1000));
  LayoutConfig pass_cfg = config_;
  bool steady = !any_leave;
  for (size_t i = 0; i < elements.size(); ++i) steady = steady && states[i]->has_pose && !states[i]->just_dragged;
  // One sequential pass in a given order, on copies of the states; returns the pass's score (the
  // total cost of its targets, plus a penalty per hidden element so that hiding fewer wins).
  std::vector<SpotCache> spot_caches(elements.size());  // free-spot scans, shared by the passes
  std::vector<SpotCache> spare_caches(elements.size());  // an element's scans on the map with its lasting cover lifted
  std::vector<PoseCostCache> pose_caches(elements.size()), spare_pose_caches(elements.size());  // likewise, the map-only costs
  auto run_pass = [&](const std::vector<size_t>& ord, std::vector<State>& sts, std::vector<PlacedElement>& outs) {
  std::vector<Shown> placed;
  for (size_t idx : ord) {
    const Element& e = elements[idx];
    State& st = sts[idx];
    PlacedElement& out = outs[idx];
    out.id = e.id;
    if (std::string why = too_large(e, map.grid()); !why.empty()) {
      out.status = ElementStatus::rejected;
      out.reason = why;
      st.has_pose = false;
      continue;
    }
    // Under a lasting cover: placed on the map with the body as an obstacle (and its scans kept
    // apart from the other elements'); where that finds no place, as usual.
    const CostMap* p_map = leave[idx] ? &*map_without_cover : &map;
    Problem p;
    p.map = p_map;
    p.e = &e;
    p.cfg = &cc;
    p.placed = &placed;
    p.anchors = &anchors;
    p.penalty = penalty;
    p.deadline = deadline;
    p.evals = &result.evaluations;
    p.out_of_time = &out_of_time;
    p.contested = &contested;
    p.spots = &spot_caches[idx];
    p.pose_costs = steady ? nullptr : &pose_caches[idx];  // the steady state has one order: nothing to share

    if (e.pinned && st.has_pose) {
      out.status = ElementStatus::pinned;
      st.pose = st.target;  // a pinned element stops where it was going
    } else {
      std::optional<ElementPose> current;
      if (st.has_pose) current = st.target;
      auto best = optimise_element(p, current, pass_cfg, steady);
      if (leave[idx] && !best.second.feasible) {  // no place off the body: it stays (the usual rules)
        p_map = &map;
        p.map = p_map;
        p.spots = &spare_caches[idx];
        p.pose_costs = steady ? nullptr : &spare_pose_caches[idx];
        best = optimise_element(p, current, pass_cfg, steady);
      } else if (leave[idx]) {
        out.reason = "moved from under a lasting hand or arm";
      }
      if (best.second.costs.crossings > 0) contested = true;  // its line crosses an earlier one's
      out.status = e.pinned ? ElementStatus::pinned : ElementStatus::placed;
      if (!best.second.feasible && !out_of_time) {
        contested = true;
        // Out of space: retry at s_min, then hide (§ "running out of space" in layout.hpp).
        Problem ps = p;
        ps.fixed_s = true;
        ps.s_fixed = e.s_min;
        std::optional<ElementPose> cur_small;
        if (current) cur_small = ElementPose{current->x, current->y, e.s_min, current->alpha};
        auto small = optimise_element(ps, cur_small, pass_cfg, steady);
        if (small.second.feasible) {
          best = small;
          if (!e.pinned) out.status = ElementStatus::shrunk;
        }
      }
      if (!best.second.feasible && !out_of_time) {
        out.status = ElementStatus::hidden;
        out.reason = std::string("no free place") + (e.dock_dir.squaredNorm() > 0 ? " on its docking side" : "") +
                     (map.integral_hidden(e.viewer) ? " that its viewer sees" : "") + ", even at s_min (lowest priority so far: hidden)";
        st.has_pose = false;
        continue;
      }
      // Hysteresis (§8.4): stay unless the new place is clearly better or the current one is lost.
      bool move = true;
      if (current && !st.just_dragged) {
        ++result.evaluations;
        const Scored now = evaluate(p, *current);
        if (now.feasible && (now.f <= best.second.f + config_.hysteresis * e.w_stability || close(*current, best.first, config_.min_move)))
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
    placed.push_back(make_shown(*p_map, e, st.target, cc));
  }
  std::vector<Element> vis;
  std::vector<ElementPose> poses;
  double score = 0;
  for (size_t i = 0; i < elements.size(); ++i) {
    if (outs[i].visible()) {
      vis.push_back(elements[i]);
      poses.push_back(sts[i].target);
    } else if (outs[i].status == ElementStatus::hidden) {
      score += penalty;
    }
  }
  return score + total_cost(map, vis, poses, cc);
  };

  // Orders to try (LayoutConfig::orders): priority order; then, within equal priority, reversed;
  // then largest first. The pass with the lowest score wins.
  std::vector<std::vector<size_t>> orders{order};
  if (steady) pass_cfg.starts = std::max(1, config_.steady_starts);
  const int n_orders = steady ? 1 : config_.orders;
  if (n_orders >= 2) {
    std::vector<size_t> rev = order;
    for (size_t i = 0; i < rev.size();) {
      size_t j = i;
      while (j < rev.size() && elements[rev[j]].priority == elements[rev[i]].priority &&
             (elements[rev[j]].pinned && states[rev[j]]->has_pose) == (elements[rev[i]].pinned && states[rev[i]]->has_pose))
        ++j;
      std::reverse(rev.begin() + static_cast<std::ptrdiff_t>(i), rev.begin() + static_cast<std::ptrdiff_t>(j));
      i = j;
    }
    if (rev != order) orders.push_back(rev);
  }
  if (n_orders >= 3) {
    std::vector<size_t> big = order;
    std::stable_sort(big.begin(), big.end(), [&](size_t a, size_t b) {
      const bool pa = elements[a].pinned && states[a]->has_pose, pb = elements[b].pinned && states[b]->has_pose;
      if (pa != pb) return pa;
      if (elements[a].priority != elements[b].priority) return elements[a].priority > elements[b].priority;
      return elements[a].width * elements[a].height > elements[b].width * elements[b].height;
    });
    if (std::find(orders.begin(), orders.end(), big) == orders.end()) orders.push_back(big);
  }
  std::vector<State> best_states;
  std::vector<PlacedElement> best_outs;
  double best_score = std::numeric_limits<double>::infinity();
  for (const auto& ord : orders) {
    if (out_of_time && !best_outs.empty()) break;
    // Further orders only when the first pass was contested: otherwise every element got the
    // best free spot it would have had alone and crossed no line, and another order could
    // only repeat that.
    if (!best_outs.empty() && config_.reorder_only_when_contested && !contested) break;
    std::vector<State> sts;
    for (State* st : states) sts.push_back(*st);
    std::vector<PlacedElement> outs(elements.size());
    const double score = run_pass(ord, sts, outs);
    if (score < best_score) {
      best_score = score;
      best_states = std::move(sts);
      best_outs = std::move(outs);
    }
  }
  for (size_t i = 0; i < elements.size(); ++i) *states[i] = best_states[i];
  result.elements = std::move(best_outs);

  // Smoothing: shown poses move toward their targets; a shown pose that would overlap another
  // shown element or an obstacle snaps to its (feasible) target instead.
  std::vector<Shown> shown;
  for (size_t idx : order) {
    const Element& e = elements[idx];
    State& st = *states[idx];
    PlacedElement& out = result.elements[idx];
    if (!out.visible()) continue;
    if (out.status != ElementStatus::pinned) {
      const double k = std::clamp(config_.smoothing, 0.0, 1.0);
      ElementPose next = st.pose;
      next.x += static_cast<float>(k * (st.target.x - st.pose.x));
      next.y += static_cast<float>(k * (st.target.y - st.pose.y));
      next.s += static_cast<float>(k * (st.target.s - st.pose.s));
      next.alpha += static_cast<float>(k * (st.target.alpha - st.pose.alpha));
      if ((next.centre() - st.target.centre()).norm() < config_.snap_distance && std::abs(next.alpha - st.target.alpha) < 1e-3f &&
          std::abs(next.s - st.target.s) < 1e-3f)
        next = st.target;
      Problem p;
      p.map = &map;
      p.e = &e;
      p.cfg = &cc;
      p.placed = &shown;
      p.anchors = &anchors;
      if (!evaluate(p, next).feasible) next = st.target;
      st.pose = next;
    }
    shown.push_back(make_shown(map, e, st.pose, cc));
  }

  // Final costs of the shown poses against all other shown elements.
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
      if (j != i && result.elements[j].visible())
        others.push_back(make_shown(map, elements[j], states[j]->pose, cc));
    Problem p;
    p.map = &map;
    p.e = &elements[i];
    p.cfg = &cc;
    p.placed = &others;
    p.anchors = &anchors;
    const Scored s = evaluate(p, st.pose);
    out.costs = s.costs;
    out.on_bad_surface = s.costs.coverage.mean_p > config_.bad_surface_p;
    if (out.on_bad_surface && out.reason.empty()) out.reason = "on bad surface (mean P above bad_surface_p): the least bad place found";
    if (!s.feasible && out.status != ElementStatus::pinned) any_infeasible = true;
    ++visible;
    if (out.on_bad_surface) ++bad;
  }
  {
    // The total counts a crossing of two leader lines once (each element's costs above count it).
    std::vector<Element> vis;
    std::vector<ElementPose> poses;
    for (size_t i = 0; i < elements.size(); ++i)
      if (result.elements[i].visible()) {
        vis.push_back(elements[i]);
        poses.push_back(states[i]->pose);
      }
    result.total_cost = total_cost(map, vis, poses, cc);
  }
  result.budget_exhausted = out_of_time;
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
  int evals = 0;
  bool oot = false;
  for (size_t i = 0; i < elements.size(); ++i) {
    Problem p;
    p.map = &map;
    p.e = &elements[i];
    p.cfg = &cfg;
    p.placed = &placed;
    p.anchors = &anchors;
    p.evals = &evals;
    p.out_of_time = &oot;
    const Scored s = evaluate(p, poses[i]);
    total += s.costs.weighted;
    ok = ok && s.feasible;
    placed.push_back(make_shown(map, elements[i], poses[i], cfg));
  }
  if (feasible) *feasible = ok;
  return total;
}

}  // namespace flowput::layout
