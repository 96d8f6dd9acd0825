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
  // (Below frames_to_up it is frames_to_up: an unseen frame never ends a touch sooner than a lifted one.)
  if (cfg.frames_to_up_unseen < 1) throw InputError(where + ": frames_to_up_unseen", "must be at least 1 frame");
  non_negative(cfg.body_touch_distance, "body_touch_distance", "metres");
  positive(cfg.lift_radius, "lift_radius", "metres");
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

std::vector<int> TouchTracker::match_bodies(const std::vector<perception::Cluster>& bodies, const std::vector<TouchContact>& contacts) {
  // The centroid of at most ~500 points spread over each body (every step-th): as good for
  // following an arm as all of its ~10⁴ points, at a twentieth of the cost.
  std::vector<Eigen::Vector3f> centroid(bodies.size(), Eigen::Vector3f::Zero());
  for (size_t b = 0; b < bodies.size(); ++b) {
    int n = 0;
    const std::vector<Eigen::Vector3f>& pts = bodies[b].points_table;
    const size_t step = std::max<size_t>(1, pts.size() / 500);
    for (size_t i = 0; i < pts.size(); i += step)
      if (pts[i].allFinite()) centroid[b] += pts[i], ++n;
    if (n) centroid[b] /= static_cast<float>(n);
  }
  // Nearest centroids first, over all pairs (a fragment of an arm listed first must not take the
  // id of the arm nearer to it).
  struct Pair {
    float d;
    size_t k, b;
  };
  std::vector<Pair> pairs;
  for (size_t b = 0; b < bodies.size(); ++b)
    for (size_t k = 0; k < bodies_.size(); ++k)
      if (const float d = (bodies_[k].centroid - centroid[b]).norm(); d < cfg_.body_match_distance) pairs.push_back({d, k, b});
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d < b.d; });
  std::vector<int> of_new(bodies.size(), -1), of_old(bodies_.size(), -1);
  for (const Pair& p : pairs)
    if (of_new[p.b] < 0 && of_old[p.k] < 0) of_new[p.b] = static_cast<int>(p.k), of_old[p.k] = static_cast<int>(p.b);
  // A body no centroid followed takes the id of the body whose live touch one of its contacts
  // continues (within body_touch_distance), unless the body that id went to continues a touch of
  // it too.
  auto touch_gap = [&](size_t b, int body_id) {
    float best = std::numeric_limits<float>::infinity();
    for (const TouchContact& c : contacts) {
      if (c.body != static_cast<int>(b) || !pressed(c, false)) continue;
      for (const Track& tr : tracks_)
        if (tr.body_id == body_id) best = std::min(best, (c.point_table - tr.contact.point_table).norm());
    }
    return best;
  };
  if (cfg_.body_touch_distance > 0)
    for (size_t b = 0; b < bodies.size(); ++b) {
      if (of_new[b] >= 0) continue;
      int k_best = -1;
      float d_best = cfg_.body_touch_distance;
      for (size_t k = 0; k < bodies_.size(); ++k)
        if (const float d = touch_gap(b, bodies_[k].id); d <= d_best) d_best = d, k_best = static_cast<int>(k);
      if (k_best < 0) continue;
      const int holder = of_old[static_cast<size_t>(k_best)];
      if (holder >= 0) {
        if (touch_gap(static_cast<size_t>(holder), bodies_[static_cast<size_t>(k_best)].id) <= cfg_.body_touch_distance) continue;
        of_new[static_cast<size_t>(holder)] = -1;
      }
      of_new[b] = k_best;
      of_old[static_cast<size_t>(k_best)] = static_cast<int>(b);
    }
  std::vector<int> ids(bodies.size(), 0);
  std::vector<Body> next;
  for (size_t b = 0; b < bodies.size(); ++b) {
    ids[b] = of_new[b] >= 0 ? bodies_[static_cast<size_t>(of_new[b])].id : next_body_++;
    next.push_back({ids[b], centroid[b]});
  }
  bodies_ = std::move(next);
  return ids;
}

bool TouchTracker::fingertip_present(const Eigen::Vector3f& p, const std::vector<perception::Cluster>& bodies) const {
  const float r2 = cfg_.lift_radius * cfg_.lift_radius;
  for (const auto& b : bodies)
    for (const auto& q : b.points_table)
      if ((q - p).squaredNorm() <= r2) return true;
  return false;
}

std::vector<int> TouchTracker::match_contacts(const std::vector<TouchContact>& contacts, const std::vector<int>& body_ids,
                                              std::vector<char>& released) const {
  auto body_of = [&](const TouchContact& c) {
    return c.body >= 0 && static_cast<size_t>(c.body) < body_ids.size() ? body_ids[static_cast<size_t>(c.body)] : 0;
  };
  // Greedy nearest matching within the same body: pressed contacts (within the release
  // threshold) first, then those above it, which only mark their touch seen.
  struct Pair {
    bool above;
    float d;
    size_t t, c;
  };
  std::vector<Pair> pairs;
  for (size_t t = 0; t < tracks_.size(); ++t)
    for (size_t c = 0; c < contacts.size(); ++c) {
      if (body_of(contacts[c]) != tracks_[t].body_id) continue;
      const float d = (contacts[c].point_table - tracks_[t].contact.point_table).norm();
      if (d <= cfg_.match_distance) pairs.push_back({!pressed(contacts[c], false), d, t, c});
    }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.above != b.above ? b.above : a.d < b.d; });
  std::vector<int> owner(contacts.size(), -1);
  std::vector<char> track_done(tracks_.size(), 0), contact_done(contacts.size(), 0);
  released.assign(tracks_.size(), 0);
  for (const Pair& p : pairs) {
    if (track_done[p.t] || contact_done[p.c]) continue;
    track_done[p.t] = contact_done[p.c] = 1;
    if (p.above) released[p.t] = 1;
    else owner[p.c] = static_cast<int>(p.t);
  }
  return owner;
}

std::vector<TouchEvent> TouchTracker::update(const std::vector<TouchContact>& contacts, const std::vector<perception::Cluster>& bodies,
                                             double time_s) {
  const std::vector<int> body_ids = match_bodies(bodies, contacts);
  auto body_of = [&](const TouchContact& c) {
    return c.body >= 0 && static_cast<size_t>(c.body) < body_ids.size() ? body_ids[static_cast<size_t>(c.body)] : 0;
  };
  // Contacts within the release threshold can continue a touch; only those within the start
  // threshold can begin one.
  std::vector<char> released;
  const std::vector<int> owner = match_contacts(contacts, body_ids, released);
  std::vector<bool> track_seen(tracks_.size(), false);
  for (const int t : owner)
    if (t >= 0) track_seen[static_cast<size_t>(t)] = true;

  std::vector<TouchEvent> ups, others;
  std::vector<Track> kept;
  for (size_t t = 0; t < tracks_.size(); ++t) {
    Track tr = tracks_[t];
    if (!track_seen[t]) {
      ++tr.missed_frames;
      // Released: its contact seen above the release threshold, or no contact and the fingertip gone.
      tr.released_frames += released[t] || (tr.down && !fingertip_present(tr.contact.fingertip_table, bodies));
      tr.pressed_frames = 0;
      const bool lifted = tr.released_frames >= cfg_.frames_to_up || tr.missed_frames >= std::max(cfg_.frames_to_up, cfg_.frames_to_up_unseen);
      if (tr.down && lifted) {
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
    tr.missed_frames = tr.released_frames = 0;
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
