#include "layout/free_spots.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace flowput::layout::detail {

namespace {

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

void start_scan(const Problem& p, float s, float search_radius, float search_step, SpotScan& scan) {
  const Element& e = *p.e;
  const surface::TableGrid& g = p.map->grid();
  const float a = std::clamp(e.facing, e.alpha_min, e.alpha_max);
  // Around the anchor, or for a docked element around its docking spot (c_pos is measured from there).
  const Eigen::Vector2f centre = e.dock_dir.squaredNorm() > 0 ? dock_target(e, {e.anchor.x(), e.anchor.y(), s, a}, *p.cfg) : e.anchor;
  const float w = e.width * s, h = e.height * s;
  const float bx = 0.5f * (w * std::abs(std::cos(a)) + h * std::abs(std::sin(a)));
  const float by = 0.5f * (w * std::abs(std::sin(a)) + h * std::abs(std::cos(a)));
  const float step = std::max({search_step, 0.25f * std::min(w, h), g.cell});
  const int n = static_cast<int>(search_radius / step);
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

// The scan of p's element at scale s: the update's (p.spots) when there is one, else `local`;
// a new one is started on the inner 5/6 of its disc.
SpotScan& scan_at(const Problem& p, float s, float search_radius, float search_step, int count, SpotScan& local) {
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
    start_scan(p, s, search_radius, search_step, *scan);
    // The inner half of the disc first: the best spots are usually near the anchor, and c_pos
    // bounds the score of everything farther out (the walk below checks that bound).
    extend_scan(p, *scan, (5 * scan->n) / 6, count);
  }
  return *scan;
}

// The placed elements that can reach the scanned disc (most are far away), and the exact test
// of a candidate centre against them.
struct NearPlaced {
  struct Near {
    const Shown* sh;
    float rs;  // bounding radius
  };
  std::vector<Near> near;
  float hw = 0, hh = 0, rr = 0, a = 0;  // the element's half sizes grown by min_gap / 2, their bounding radius, its angle

  bool intersects(const Eigen::Vector2f& c) const {
    const RotatedRect r{c, hw, hh, a};
    for (const Near& nb : near) {
      if ((nb.sh->grown.centre - c).squaredNorm() >= (rr + nb.rs) * (rr + nb.rs)) continue;  // bounding circles first
      if (rects_intersect(r, nb.sh->grown)) return true;
    }
    return false;
  }
};

NearPlaced near_placed(const Problem& p, float s, float a, float search_radius) {
  const Element& e = *p.e;
  const float w = e.width * s, h = e.height * s;
  const float reach = search_radius + 0.5f * std::hypot(w, h) + p.cfg->min_gap;
  NearPlaced np;
  for (const Shown& sh : *p.placed) {
    const float rs = std::sqrt(sh.grown.half_w * sh.grown.half_w + sh.grown.half_h * sh.grown.half_h);
    if ((sh.grown.centre - e.anchor).norm() < reach + rs) np.near.push_back({&sh, rs});
  }
  np.hw = 0.5f * w + 0.5f * p.cfg->min_gap;
  np.hh = 0.5f * h + 0.5f * p.cfg->min_gap;
  np.rr = std::sqrt(np.hw * np.hw + np.hh * np.hh);
  np.a = a;
  return np;
}

// Accepts a candidate as a start unless it is near an accepted one or overlaps a placed element.
void offer(const Problem& p, const SpotScan::Cand& cd, float s, float a, float step, std::vector<ElementPose>& out) {
  for (const ElementPose& o : out)
    if ((o.centre() - cd.c).norm() < 2.5f * step) return;
  const ElementPose v{cd.c.x(), cd.c.y(), s, a};
  const RotatedRect r = element_rect(*p.e, v, 0.5f * p.cfg->min_gap);
  for (const Shown& sh : *p.placed)
    if (overlap_area(r, sh.grown) > 0) return;
  out.push_back(v);
}

// One walk over the scanned free candidates in map-score order, until `count` starts are found;
// those overlapping a placed element score above the penalty (deferred, with the blocked ones).
struct Walk {
  std::vector<ElementPose> out;
  std::vector<SpotScan::Cand> deferred;
  bool first_taken = false;  // the best free candidate overlaps a placed element
  double first_score = std::numeric_limits<double>::infinity(), last_score = 0;  // of the candidates walked
};

Walk walk(const Problem& p, SpotScan& scan, const NearPlaced& near, float s, float a, int count) {
  Walk w;
  std::vector<SpotScan::Cand>& cands = scan.cands;
  bool first_free = true;
  for (size_t ci = 0; ci < cands.size() && static_cast<int>(w.out.size()) < count; ++ci) {
    if (ci == scan.sorted) {  // rarely needed: sort the rest
      std::sort(cands.begin() + static_cast<std::ptrdiff_t>(ci), cands.end(), cand_better);
      scan.sorted = cands.size();
    }
    const SpotScan::Cand& cd = cands[ci];
    if (cd.score >= scan.unscanned_bound) break;  // an unscanned candidate might come first
    const bool taken = near.intersects(cd.c);
    if (first_free) {
      w.first_taken = taken;
      w.first_score = cd.score;
      first_free = false;
    }
    w.last_score = cd.score;
    if (taken) {
      w.deferred.push_back({cd.score + p.penalty, cd.c, cd.order, true});
      continue;
    }
    offer(p, cd, s, a, scan.step, w.out);
  }
  return w;
}

}  // namespace

std::vector<ElementPose> free_spots(const Problem& p, float s, float search_radius, float search_step, int count) {
  const Element& e = *p.e;
  SpotScan local;
  SpotScan& scan = scan_at(p, s, search_radius, search_step, count, local);
  const float a = std::clamp(e.facing, e.alpha_min, e.alpha_max);
  const NearPlaced near = near_placed(p, s, a, search_radius);
  for (;;) {
    Walk w = walk(p, scan, near, s, a, count);
    // The walk is the one over the whole disc only if it found its starts (and the best free
    // spot) below the bound of everything not yet scanned; else scan the rest and walk again.
    if (!scan.complete() && !(static_cast<int>(w.out.size()) == count && w.first_score < scan.unscanned_bound &&
                              w.last_score < scan.unscanned_bound)) {
      extend_scan(p, scan, scan.n, count);
      continue;
    }
    // The best place on the map alone is covered by an element placed before: order matters.
    if (w.first_taken && p.contested) *p.contested = true;
    if (static_cast<int>(w.out.size()) < count) {
      // Not enough free starts: the taken ones and the blocked ones in the order of their
      // penalised scores.
      w.deferred.insert(w.deferred.end(), scan.blocked.begin(), scan.blocked.end());
      std::sort(w.deferred.begin(), w.deferred.end(), cand_better);
      for (const SpotScan::Cand& cd : w.deferred) {
        if (static_cast<int>(w.out.size()) >= count) break;
        offer(p, cd, s, a, scan.step, w.out);
      }
    }
    return w.out;
  }
}

}  // namespace flowput::layout::detail
