#include "touch/touch_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "touch/config_check.hpp"
#include "core/error.hpp"

namespace flowput::touch {

const char* to_string(TouchPhase p) {
  switch (p) {
    case TouchPhase::down: return "down";
    case TouchPhase::move: return "move";
    case TouchPhase::up: return "up";
  }
  return "?";
}

void check_config(const TouchTrackerConfig& cfg, const std::string& where) {
  auto positive = [&](float v, const char* key, const char* unit) { config_check::positive(v, where, key, unit); };
  auto non_negative = [&](float v, const char* key, const char* unit) { config_check::non_negative(v, where, key, unit); };
  non_negative(cfg.fingertip_clearance, "fingertip_clearance", "metres");
  non_negative(cfg.down_sigmas, "down_sigmas", "σ");
  non_negative(cfg.beta, "beta", "Hz per m/s");
  positive(cfg.up_sigmas, "up_sigmas", "σ");
  positive(cfg.match_distance, "match_distance", "metres");
  positive(cfg.body_match_distance, "body_match_distance", "metres");
  positive(cfg.min_cutoff_hz, "min_cutoff_hz", "Hz");
  positive(cfg.derivative_cutoff_hz, "derivative_cutoff_hz", "Hz");
  if (cfg.up_sigmas < cfg.down_sigmas)
    throw InputError(where + ": up_sigmas", "must not be below down_sigmas (hysteresis: " + std::to_string(cfg.up_sigmas) + " < " +
                                                std::to_string(cfg.down_sigmas) + ")");
  if (cfg.frames_to_down < 1) throw InputError(where + ": frames_to_down", "must be at least 1 frame");
  if (cfg.frames_to_up < 1) throw InputError(where + ": frames_to_up", "must be at least 1 frame");
}

TouchTracker::TouchTracker(TouchTrackerConfig cfg) : cfg_(cfg) {}

bool TouchTracker::pressed(const TouchContact& c, bool start) const {
  const float k = start ? cfg_.down_sigmas : cfg_.up_sigmas;
  return c.clearance <= cfg_.fingertip_clearance + k * c.sigma;
}

int TouchTracker::active_touches() const {
  return static_cast<int>(std::count_if(tracks_.begin(), tracks_.end(), [](const Track& t) { return t.down; }));
}

Eigen::Vector3f TouchTracker::Filter::step(const Eigen::Vector3f& v, double dt, const TouchTrackerConfig& cfg) {
  // One-Euro filter (Casiez, Roussel, Vogel 2012): alpha(fc) = 1 / (1 + 1 / (2π fc dt)).
  auto alpha = [&](float fc) { return static_cast<float>(1.0 / (1.0 + 1.0 / (2 * M_PI * fc * std::max(dt, 1e-4)))); };
  if (!init) {
    x = v;
    dx.setZero();
    init = true;
    return x;
  }
  const Eigen::Vector3f raw_dx = (v - x) / static_cast<float>(std::max(dt, 1e-4));
  const float ad = alpha(cfg.derivative_cutoff_hz);
  dx = ad * raw_dx + (1 - ad) * dx;
  const float a = alpha(cfg.min_cutoff_hz + cfg.beta * dx.norm());
  x = a * v + (1 - a) * x;
  return x;
}

std::vector<int> TouchTracker::match_bodies(const std::vector<perception::Cluster>& bodies) {
  std::vector<int> ids(bodies.size(), 0);
  std::vector<Body> next;
  std::vector<bool> used(bodies_.size(), false);
  for (size_t b = 0; b < bodies.size(); ++b) {
    // The centroid of at most ~500 points spread over the body (every step-th): as good for
    // following an arm as all of its ~10⁴ points, at a twentieth of the cost.
    Eigen::Vector3f c = Eigen::Vector3f::Zero();
    int n = 0;
    const std::vector<Eigen::Vector3f>& pts = bodies[b].points_table;
    const size_t step = std::max<size_t>(1, pts.size() / 500);
    for (size_t i = 0; i < pts.size(); i += step)
      if (pts[i].allFinite()) c += pts[i], ++n;
    if (n) c /= static_cast<float>(n);
    int best = -1;
    float best_d = cfg_.body_match_distance;
    for (size_t k = 0; k < bodies_.size(); ++k)
      if (!used[k] && (bodies_[k].centroid - c).norm() < best_d) best_d = (bodies_[k].centroid - c).norm(), best = static_cast<int>(k);
    int id;
    if (best >= 0) {
      used[static_cast<size_t>(best)] = true;
      id = bodies_[static_cast<size_t>(best)].id;
    } else {
      id = next_body_++;
    }
    ids[b] = id;
    next.push_back({id, c});
  }
  bodies_ = std::move(next);
  return ids;
}

std::vector<TouchEvent> TouchTracker::update(const std::vector<TouchContact>& contacts, const std::vector<perception::Cluster>& bodies,
                                             double time_s) {
  const std::vector<int> body_ids = match_bodies(bodies);
  auto body_of = [&](const TouchContact& c) {
    return c.body >= 0 && static_cast<size_t>(c.body) < body_ids.size() ? body_ids[static_cast<size_t>(c.body)] : 0;
  };
  // Contacts within the release threshold can continue a touch; only those within the start
  // threshold can begin one.
  std::vector<int> owner(contacts.size(), -1);
  std::vector<bool> track_seen(tracks_.size(), false);
  // Greedy nearest matching, same body and same surface target.
  struct Pair {
    float d;
    size_t t, c;
  };
  std::vector<Pair> pairs;
  for (size_t t = 0; t < tracks_.size(); ++t)
    for (size_t c = 0; c < contacts.size(); ++c) {
      const Track& tr = tracks_[t];
      if (body_of(contacts[c]) != tr.body_id) continue;
      if (!pressed(contacts[c], false)) continue;
      const float d = (contacts[c].point_table - tr.contact.point_table).norm();
      if (d <= cfg_.match_distance) pairs.push_back({d, t, c});
    }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d < b.d; });
  for (const Pair& p : pairs) {
    if (track_seen[p.t] || owner[p.c] >= 0) continue;
    track_seen[p.t] = true;
    owner[p.c] = static_cast<int>(p.t);
  }

  std::vector<TouchEvent> ups, others;
  std::vector<Track> kept;
  for (size_t t = 0; t < tracks_.size(); ++t) {
    Track tr = tracks_[t];
    if (!track_seen[t]) {
      ++tr.missed_frames;
      tr.pressed_frames = 0;
      if (tr.down && tr.missed_frames >= cfg_.frames_to_up) {
        TouchEvent e{tr.id, tr.body_id, TouchPhase::up, time_s, tr.contact, tr.f_table.x, tr.f_object.x, {}};
        ups.push_back(e);
        continue;
      }
      if (!tr.down && tr.missed_frames >= 1) continue;  // a candidate that did not hold
      kept.push_back(tr);
      continue;
    }
    size_t c = 0;
    while (owner[c] != static_cast<int>(t)) ++c;
    const TouchContact& ct = contacts[c];
    const double dt = time_s - tr.time_s;
    // A touch moving onto another surface restarts its object-frame filter.
    if (ct.surface != tr.contact.surface || ct.object_id != tr.contact.object_id) tr.f_object.init = false;
    tr.contact = ct;
    tr.time_s = time_s;
    tr.missed_frames = 0;
    tr.f_table.step(ct.point_table, dt, cfg_);
    tr.f_object.step(ct.point_object, dt, cfg_);
    if (tr.down) {
      others.push_back({tr.id, tr.body_id, TouchPhase::move, time_s, ct, tr.f_table.x, tr.f_object.x, {}});
    } else if (pressed(ct, true)) {
      if (++tr.pressed_frames >= cfg_.frames_to_down) {
        tr.down = true;
        others.push_back({tr.id, tr.body_id, TouchPhase::down, time_s, ct, tr.f_table.x, tr.f_object.x, {}});
      }
    } else {
      tr.pressed_frames = 0;
    }
    kept.push_back(tr);
  }
  // New candidates from unowned contacts that are pressed hard enough to start.
  for (size_t c = 0; c < contacts.size(); ++c) {
    if (owner[c] >= 0 || !pressed(contacts[c], true)) continue;
    Track tr;
    tr.id = next_touch_++;
    tr.body_id = body_of(contacts[c]);
    tr.contact = contacts[c];
    tr.time_s = time_s;
    tr.pressed_frames = 1;
    tr.f_table.step(contacts[c].point_table, 0, cfg_);
    tr.f_object.step(contacts[c].point_object, 0, cfg_);
    if (tr.pressed_frames >= cfg_.frames_to_down) {
      tr.down = true;
      others.push_back({tr.id, tr.body_id, TouchPhase::down, time_s, contacts[c], tr.f_table.x, tr.f_object.x, {}});
    }
    kept.push_back(tr);
  }
  tracks_ = std::move(kept);
  ups.insert(ups.end(), others.begin(), others.end());
  return ups;
}

}  // namespace flowput::touch
