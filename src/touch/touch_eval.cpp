#include "touch/touch_eval.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <utility>

namespace flowput::touch {

Eigen::Vector3f SurfaceScore::mean_error() const {
  Eigen::Vector3f m = Eigen::Vector3f::Zero();
  for (const auto& e : errors) m += e;
  return errors.empty() ? m : Eigen::Vector3f(m / static_cast<float>(errors.size()));
}

Eigen::Vector3f SurfaceScore::sigma() const {
  if (errors.size() < 2) return Eigen::Vector3f::Zero();
  const Eigen::Vector3f m = mean_error();
  Eigen::Vector3f s = Eigen::Vector3f::Zero();
  for (const auto& e : errors) s += (e - m).cwiseAbs2();
  return (s / static_cast<float>(errors.size() - 1)).cwiseSqrt();
}

double median_of(std::vector<int> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

namespace {
struct Episode {
  int hand, first, last;
  std::string type;
  std::map<int, Eigen::Vector3f> points;  // frame → contact point
  std::string region;                     // of the first frame
};
struct Tracked {
  int id = 0, down = -1, up = -1;
  std::map<int, Eigen::Vector3f> positions;
  std::string region;  // the down's
  bool used = false;
};
}  // namespace

TouchEvalResult evaluate_touches(const std::vector<GtContactRecord>& gt, const std::vector<EventRecord>& events, const TouchEvalConfig& cfg) {
  // Ground-truth touches: runs of touching frames per hand.
  std::vector<GtContactRecord> g = gt;
  std::sort(g.begin(), g.end(), [](const auto& a, const auto& b) { return a.hand != b.hand ? a.hand < b.hand : a.frame < b.frame; });
  std::vector<Episode> episodes;
  for (const auto& c : g) {
    if (!c.touching) continue;
    if (!episodes.empty() && episodes.back().hand == c.hand && episodes.back().last + 1 == c.frame && episodes.back().type == c.surface_type) {
      episodes.back().last = c.frame;
    } else {
      episodes.push_back({c.hand, c.frame, c.frame, c.surface_type, {}, c.region});
    }
    episodes.back().points[c.frame] = c.point_table;
  }
  // The fingertip's gap per (hand, frame) and surface type, for early_gap.
  std::map<std::pair<int, int>, std::pair<std::string, float>> gaps;
  if (cfg.early_gap > 0)
    for (const auto& c : g)
      if (c.gap >= 0) gaps[{c.hand, c.frame}] = {c.surface_type, c.gap};
  auto close_at = [&](const Episode& ep, int frame) {
    const auto it = gaps.find({ep.hand, frame});
    return it != gaps.end() && it->second.first == ep.type && it->second.second <= cfg.early_gap;
  };
  std::map<int, Tracked> tracked;
  for (const auto& e : events) {
    Tracked& t = tracked[e.touch_id];
    t.id = e.touch_id;
    if (e.phase == "down" && t.down < 0) t.down = e.frame, t.region = e.region;
    if (e.phase == "up") t.up = e.frame;
    else t.positions[e.frame] = e.position_table;
  }
  TouchEvalResult out;
  out.tracked_touches = static_cast<int>(std::count_if(tracked.begin(), tracked.end(), [](const auto& kv) { return kv.second.down >= 0; }));
  std::sort(episodes.begin(), episodes.end(), [](const Episode& a, const Episode& b) { return a.first < b.first; });
  for (const Episode& ep : episodes) {
    SurfaceScore& s = out.surfaces[ep.type];
    ++s.touches;
    ++out.touches;
    Tracked* best = nullptr;
    for (auto& [id, t] : tracked) {
      if (t.used || t.down < 0 || t.down > ep.last) continue;
      if (t.down < ep.first - cfg.early_frames && !close_at(ep, t.down)) continue;
      const Eigen::Vector3f& p_true = ep.points.begin()->second;
      if ((t.positions.at(t.down) - p_true).norm() > cfg.match_radius) continue;
      if (!best || t.down < best->down) best = &t;
    }
    if (!best) continue;
    best->used = true;
    ++s.detected;
    ++out.detected;
    s.latency_down.push_back(best->down - ep.first);
    if (best->up >= 0) s.latency_up.push_back(best->up - (ep.last + 1));
    if (!ep.region.empty() || !best->region.empty()) {
      ++s.region_touches;
      ++out.region_touches;
      const bool right = ep.region == best->region;
      s.region_correct += right;
      out.region_correct += right;
    }
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    int n = 0;
    for (const auto& [f, p] : ep.points) {
      const auto it = best->positions.find(f);
      if (it == best->positions.end()) continue;
      sum += it->second - p;
      ++n;
    }
    if (n > 0) s.errors.push_back(sum / static_cast<float>(n));
  }
  for (const auto& [id, t] : tracked)
    if (t.down >= 0 && !t.used) {
      ++out.false_touches;
      out.false_touch_frames.push_back(t.down);
      out.false_touch_ids.push_back(id);
    }
  return out;
}

}  // namespace flowput::touch
