#include "layout/objective.hpp"

#include <algorithm>
#include <cmath>

namespace flowput::layout::detail {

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

namespace {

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

}  // namespace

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

Problem scoring_problem(const CostMap& map, const Element& e, const CostConfig& cfg, const std::vector<Shown>& placed,
                        const std::vector<Eigen::Vector2f>& anchors) {
  Problem p;
  p.map = &map;
  p.e = &e;
  p.cfg = &cfg;
  p.placed = &placed;
  p.anchors = &anchors;
  return p;
}

}  // namespace flowput::layout::detail
