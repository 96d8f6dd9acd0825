// touch_bench WORK random: the randomised touch benchmark (docs/TOUCH.md, "Random touch
// benchmark"). Scenes from random_touch.hpp, each run through the simulator, perception, touch
// detection and tracking frame by frame; the events scored against the simulator's contact
// ground truth by touch::evaluate_touches (the scorer of `flowput eval touch`), one ground-truth
// key per episode so that each touch's detection, latency and error can be grouped by class.
// Writes WORK/touch_random.md and prints it.
//
// Options (environment): TOUCH_RANDOM_SCENES (default 80), TOUCH_RANDOM_SEED (19),
// TOUCH_RANDOM_THREADS (2), TOUCH_RANDOM_NOISE (a YAML map for camera.noise, default: today's
// noise; e.g. the real-desk preset once the noise model has one), TOUCH_RANDOM_MODELS (the
// folder of foreign meshes, default ../shared/data/models), TOUCH_RANDOM_HAND (finger, or
// capsule: the detector's own fingertip model, for comparison); development: TOUCH_RANDOM_INCIDENCE,
// TOUCH_RANDOM_FRAMES_TO_DOWN (the tracker's frames_to_down), TOUCH_RANDOM_DEBUG, TOUCH_RANDOM_TRACE.
#include "random_bench.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "perception/pipeline.hpp"
#include "random_touch.hpp"
#include "sim/depth_noise.hpp"
#include "sim/simulator.hpp"
#include "touch/touch_contacts.hpp"
#include "touch/touch_eval.hpp"
#include "touch/touch_tracker.hpp"

namespace flowput::touchbench {

namespace {

double thread_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}

template <typename T>
T percentile(std::vector<T> v, double q) {
  if (v.empty()) return T{};
  std::sort(v.begin(), v.end());
  const size_t k = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1;
  return v[std::min(k, v.size() - 1)];
}

// One touch episode's score.
struct TouchResult {
  std::string kind;
  bool in_gt = false;      // the simulator reported it touching
  bool detected = false;
  bool detected_gap = false;  // with a down counted from 10 mm above the surface (TouchEvalConfig::early_gap)
  int latency_down = 0, latency_up = 0;
  bool has_up = false, has_error = false, on_object = false;
  Eigen::Vector3f error_table = Eigen::Vector3f::Zero(), error_object = Eigen::Vector3f::Zero();
};

struct FalseTouch {
  std::string cause;
  std::string during;  // the hand's episode kind at the time ("" none)
  float gap = 0;       // of a hover
  bool on_passed = false;
};

// What one frame's contact search found, kept for explaining the missed touches afterwards.
struct FoundContact {
  Eigen::Vector3f point = Eigen::Vector3f::Zero();
  float clearance = 0, threshold = 0;  // metres: the contact's clearance, the tracker's start threshold
  std::string model;                   // "" for the table
};
struct FrameFound {
  std::vector<FoundContact> contacts;
  std::vector<std::string> tracked;  // models with a live (not lost) track
  touch::ContactStats stats;
};

struct SceneResult {
  std::vector<TouchResult> touches;
  std::vector<std::string> miss_causes;  // per missed touch: "class\tcause"
  std::vector<FalseTouch> falses;
  int hover_episodes[4] = {0, 0, 0, 0};
  int arm_passes = 0, passed_downs = 0;
  int false_gap = 0;  // false touches with TouchEvalConfig::early_gap
  float min_clearance = 1;                  // metres: the lowest the hand came over its box
  float design_min = 1, design_max = 0;     // metres: the clearances the generator drew
  double presence_s = 0;
  std::vector<double> two_hand_ms, two_hand_alone_ms;
  std::vector<float> finger_widths;
  int frames = 0;
};

// The episode of hand h going on at time t (its approach to its lift-off, widened by the
// simulator's approach and lift times), -1 none.
int episode_at(const RandomScene& rs, int hand, double t, double before = 0.4, double after = 0.35) {
  for (size_t k = 0; k < rs.episodes.size(); ++k) {
    const Episode& e = rs.episodes[k];
    if (e.hand == hand && t >= e.start - before && t <= e.end + after) return static_cast<int>(k);
  }
  return -1;
}

struct Down {
  int frame, id, body_id;
  Eigen::Vector3f position, fingertip;
  touch::SurfaceKind surface;
  std::string model;
  touch::TouchContact contact;
};

// What made a false touch: the part of a hand nearest to the contact's estimated fingertip.
FalseTouch attribute(const RandomScene& rs, const sim::Simulator& sim, const Down& d) {
  FalseTouch out;
  const double t = d.frame / static_cast<double>(rs.scenario.fps);
  const sim::SceneState st = sim.state_at(t);
  out.on_passed = d.model == "passed";
  float best = 1e9f;
  int hand = -1;
  sim::HandPart::Kind kind = sim::HandPart::forearm;
  for (size_t h = 0; h < st.hands.size(); ++h) {
    if (!st.hands[h]) continue;
    sim::HandPart::Kind k = sim::HandPart::forearm;
    const float dist = sim::distance_to_hand(sim::hand_parts(*st.hands[h], sim.hand_geometry(h)), d.fingertip, &k);
    if (dist < best) best = dist, hand = static_cast<int>(h), kind = k;
  }
  const int ep = hand >= 0 ? episode_at(rs, hand, t, 0.9, 0.8) : -1;
  if (ep >= 0) {
    out.during = rs.episodes[static_cast<size_t>(ep)].kind;
    out.gap = rs.episodes[static_cast<size_t>(ep)].gap;
  }
  const bool at_tip = hand >= 0 && (d.fingertip - st.hands[static_cast<size_t>(hand)]->fingertip).norm() < 0.03f;
  if (hand < 0 || best > 0.03f) out.cause = "flying pixels (no hand part within 3 cm)";
  else if (at_tip && out.during == "hover") out.cause = "hover";
  else if (at_tip) out.cause = "fingertip: a second or misplaced touch";
  else if (d.surface == touch::SurfaceKind::object) out.cause = "arm over an object";
  else if (kind == sim::HandPart::palm) out.cause = "palm";
  else if (kind == sim::HandPart::curled_finger || kind == sim::HandPart::thumb) out.cause = "curled fingers";
  else out.cause = "arm (over the table)";
  return out;
}

// Touch detection + tracking alone on recorded perception output, `repeats` passes (a median over
// passes drops those another process interrupted); per frame the median of its passes.
std::vector<double> time_alone(const std::vector<perception::FrameResult>& inputs, const perception::ModelDatabase& db, const touch::ContactCamera& cam,
                               const touch::ContactConfig& cfg, int repeats) {
  std::vector<std::vector<double>> per(inputs.size());
  for (int rep = 0; rep < repeats; ++rep) {
    touch::TouchTracker tracker;
    for (size_t i = 0; i < inputs.size(); ++i) {
      const double t0 = thread_ms();
      const touch::ContactResult c = touch::find_contacts(inputs[i].bodies, inputs[i].objects, db, cam, cfg);
      tracker.update(c.contacts, inputs[i].bodies, inputs[i].time_s);
      per[i].push_back(thread_ms() - t0);
    }
  }
  std::vector<double> out;
  for (auto& v : per) out.push_back(percentile(v, 0.5));
  return out;
}

// TOUCH_RANDOM_TRACE=SEED: per frame of that scene, its ground-truth contacts and the contacts
// found (surface, clearance against the start threshold, distance to the nearest true contact,
// how far the body reaches beyond), and the rejections.
bool trace_scene(std::uint64_t seed) {
  const char* s = std::getenv("TOUCH_RANDOM_TRACE");
  return s && std::strtoull(s, nullptr, 10) == seed;
}

void trace_frame(int i, const BopFrame& f, const touch::ContactResult& c, const touch::TouchTracker& tracker) {
  std::fprintf(stderr, "frame %d:", i);
  for (const auto& g : f.contacts)
    std::fprintf(stderr, " gt[h%d %s %.0f,%.0f,%.0f]", g.hand, g.touching ? "touch" : "near", g.point_table.x() * 1e3, g.point_table.y() * 1e3,
                 g.point_table.z() * 1e3);
  const touch::ContactStats& s = c.stats;
  std::fprintf(stderr, " | areas %d small %d large %d detached %d sibling %d behind %d not_end %d\n", s.areas, s.rejected_small, s.rejected_large,
               s.rejected_detached, s.rejected_sibling, s.rejected_behind_surface, s.rejected_not_end);
  for (const auto& k : c.contacts) {
    float dmin = 1e9f;
    for (const auto& g : f.contacts) dmin = std::min(dmin, (g.point_table - k.point_table).norm());
    std::fprintf(stderr, "   %s b%d clear %.1f thr %.1f  gt %.1f mm  beyond %.1f tip %d finger %d at %.0f,%.0f,%.0f\n", touch::to_string(k.surface), k.body,
                 k.clearance * 1e3, (tracker.config().fingertip_clearance + tracker.config().down_sigmas * k.sigma) * 1e3, dmin * 1e3, k.beyond * 1e3,
                 k.tip_points, k.has_finger, k.point_table.x() * 1e3, k.point_table.y() * 1e3, k.point_table.z() * 1e3);
  }
}

// Why a ground-truth touch (episode k) was missed, from what the frames found. In order:
//  - "object not tracked": the touched object had no live track in any frame in contact;
//  - "down too early": a touch went down within 3 cm of the contact more than the scorer's 3
//    frames before it and was still down at the contact (the approach counted as the touch);
//  - "down > 3 cm away": a down in the scorer's window, but farther than 3 cm from the contact;
//  - "no contact within 3 cm": no contact found near the true one in any frame in contact (the
//    frames' rejections by step follow: which step dropped the fingertip's area);
//  - "never pressed": contacts found near it, never two frames in a row at or below the start
//    threshold (the lowest clearance and its threshold follow);
//  - "pressed, no down": the tracker's (matching, or the down given to another touch).
std::string miss_cause(const RandomScene& rs, int k, const std::vector<touch::GtContactRecord>& gt, const std::vector<touch::EventRecord>& events,
                       const std::vector<FrameFound>& found) {
  const Episode& e = rs.episodes[static_cast<size_t>(k)];
  const std::string key = "episode " + std::to_string(k);
  std::vector<const touch::GtContactRecord*> in;
  for (const auto& g : gt)
    if (g.surface_type == key && g.touching) in.push_back(&g);
  if (in.empty()) return "no contact frames";
  const int first = in.front()->frame, last = in.back()->frame;
  const Eigen::Vector3f p0 = in.front()->point_table;
  const std::string model = e.object >= 0 ? rs.scenario.objects[static_cast<size_t>(e.object)].name : std::string();
  if (!model.empty()) {
    bool tracked = false;
    for (const auto* g : in)
      for (const auto& m : found[static_cast<size_t>(g->frame)].tracked) tracked |= m == model;
    if (!tracked) return "object not tracked (" + rs.scenario.objects[static_cast<size_t>(e.object)].model + ")";
  }
  // Downs near the contact: too early (and still down at the contact), or in the window but far.
  std::map<int, int> down_frame, up_frame;
  std::map<int, Eigen::Vector3f> down_at;
  for (const auto& ev : events) {
    if (ev.phase == "down") down_frame[ev.touch_id] = ev.frame, down_at[ev.touch_id] = ev.position_table;
    if (ev.phase == "up") up_frame[ev.touch_id] = ev.frame;
  }
  char buf[256];
  for (const auto& [id, fr] : down_frame) {
    const float d = (down_at[id] - p0).norm();
    const bool alive = !up_frame.count(id) || up_frame[id] >= first;
    if (fr < first - 3 && alive && d < 0.03f) {
      float gap = -1;
      for (const auto& g : gt)
        if (g.surface_type == key && g.frame == fr) gap = g.gap;
      std::snprintf(buf, sizeof buf, "down too early (%d frames before the contact, the fingertip %.1f mm from the surface)", first - fr, gap * 1e3);
      return buf;
    }
  }
  // (Within 10 cm: a down farther away is another finger's.)
  for (const auto& [id, fr] : down_frame)
    if (fr >= first - 3 && fr <= last && (down_at[id] - p0).norm() >= 0.03f && (down_at[id] - p0).norm() < 0.1f) {
      std::snprintf(buf, sizeof buf, "down > 3 cm away (%.0f mm)", (down_at[id] - p0).norm() * 1e3);
      return buf;
    }
  int near_frames = 0, run = 0, best_run = 0;
  float best = 1e9f, best_thr = 0;
  touch::ContactStats sum;
  for (const auto* g : in) {
    const FrameFound& ff = found[static_cast<size_t>(g->frame)];
    bool near = false, pressed = false;
    for (const auto& c : ff.contacts) {
      if ((c.point - g->point_table).norm() > 0.03f) continue;
      near = true;
      pressed |= c.clearance <= c.threshold;
      if (c.clearance - c.threshold < best - best_thr) best = c.clearance, best_thr = c.threshold;
    }
    near_frames += near;
    run = pressed ? run + 1 : 0;
    best_run = std::max(best_run, run);
    const touch::ContactStats& s = ff.stats;
    sum.areas += s.areas, sum.rejected_small += s.rejected_small, sum.rejected_large += s.rejected_large;
    sum.rejected_detached += s.rejected_detached, sum.rejected_sibling += s.rejected_sibling;
    sum.rejected_behind_surface += s.rejected_behind_surface, sum.rejected_not_end += s.rejected_not_end;
  }
  if (near_frames == 0) {
    std::snprintf(buf, sizeof buf, "no contact within 3 cm (%zu frames; rejected: small %d, large %d, detached %d, behind %d, not end %d, sibling %d)", in.size(),
                  sum.rejected_small, sum.rejected_large, sum.rejected_detached, sum.rejected_behind_surface, sum.rejected_not_end, sum.rejected_sibling);
    return buf;
  }
  if (best_run < 2) {
    std::snprintf(buf, sizeof buf, "never pressed (near in %d of %zu frames, lowest clearance %.1f mm, threshold %.1f)", near_frames, in.size(), best * 1e3,
                  best_thr * 1e3);
    return buf;
  }
  return "pressed, no down (tracker)";
}

// The first words of a miss cause (its kind, without the numbers).
std::string cause_kind(const std::string& cause) {
  const size_t p = cause.find(" (");
  return p == std::string::npos ? cause : cause.substr(0, p);
}

SceneResult run_scene(const RandomScene& rs) {
  SceneResult out;
  const sim::Scenario& sc = rs.scenario;
  const sim::Simulator sim(sc);
  for (size_t h = 0; h < sc.hands.size(); ++h) out.finger_widths.push_back(2 * sim.hand_geometry(h).finger_radius);
  perception::ModelDatabase db;
  for (size_t k = 0; k < sim.object_models().size(); ++k) db.add(perception::ObjectModel(sc.objects[k].name, sim.object_models()[k]));
  perception::Perception per(db, sim.depth_camera(), sim.T_table_camera());
  const touch::ContactCamera cam = touch::ContactCamera::from(sim.depth_camera(), sim.T_table_camera());
  touch::ContactConfig cfg;
  cfg.sigma.samples = axial_sigma_table(sc.camera.noise);
  // Development switch: TOUCH_RANDOM_INCIDENCE=0/1 sets ContactConfig::explain_by_incidence.
  if (const char* v = std::getenv("TOUCH_RANDOM_INCIDENCE")) cfg.explain_by_incidence = std::atoi(v) != 0;
  touch::TouchTrackerConfig tracker_cfg;
  // Development switch: TOUCH_RANDOM_FRAMES_TO_DOWN=N sets TouchTrackerConfig::frames_to_down.
  if (const char* v = std::getenv("TOUCH_RANDOM_FRAMES_TO_DOWN")) tracker_cfg.frames_to_down = std::atoi(v);
  touch::TouchTracker tracker(tracker_cfg);
  std::vector<touch::GtContactRecord> gt;
  std::vector<touch::EventRecord> events;
  std::vector<Down> downs;
  std::vector<perception::FrameResult> two_hand_inputs;
  std::map<int, Eigen::Matrix3f> R_first;  // per episode: the object's rotation at its first contact frame
  std::vector<FrameFound> found;           // per frame
  BopFrame f;
  for (int i = 0; i < sc.frames; ++i) {
    sim.frame(i, f);
    const perception::FrameResult r = per.process(f.depth, f.timestamp_s);
    const double t0 = thread_ms();
    const touch::ContactResult c = touch::find_contacts(r.bodies, r.objects, db, cam, cfg);
    const std::vector<touch::TouchEvent> ev = tracker.update(c.contacts, r.bodies, f.timestamp_s);
    const double ms = thread_ms() - t0;
    {
      FrameFound ff;
      ff.stats = c.stats;
      for (const auto& k : c.contacts)
        ff.contacts.push_back({k.point_table, k.clearance, tracker.config().fingertip_clearance + tracker.config().down_sigmas * k.sigma,
                               k.surface == touch::SurfaceKind::object ? k.model_name : std::string()});
      for (const auto& o : r.objects)
        if (o.status != perception::TrackStatus::lost) ff.tracked.push_back(o.model_name);
      found.push_back(std::move(ff));
    }
    const sim::SceneState st = sim.state_at(f.timestamp_s);
    const int present = static_cast<int>(std::count_if(st.hands.begin(), st.hands.end(), [](const auto& h) { return h.has_value(); }));
    if (present > 0) out.presence_s += 1.0 / sc.fps;
    if (present == 2 && r.bodies.size() >= 2) {
      out.two_hand_ms.push_back(ms);
      if (two_hand_inputs.size() < 60) two_hand_inputs.push_back(r);
    }
    if (trace_scene(sc.seed)) {
      trace_frame(i, f, c, tracker);
      for (size_t k = 0; k < r.objects.size(); ++k) {
        const auto& o = r.objects[k];
        std::fprintf(stderr, "   object %s status %d at %.0f,%.0f,%.0f\n", o.model_name.c_str(), static_cast<int>(o.status), o.T_table_object.translation().x() * 1e3,
                     o.T_table_object.translation().y() * 1e3, o.T_table_object.translation().z() * 1e3);
      }
      for (size_t k = 0; k < st.T_table_object.size(); ++k)
        std::fprintf(stderr, "   truth %s at %.0f,%.0f,%.0f\n", sc.objects[k].name.c_str(), st.T_table_object[k].translation().x() * 1e3,
                     st.T_table_object[k].translation().y() * 1e3, st.T_table_object[k].translation().z() * 1e3);
    }
    for (const auto& e : ev) {
      if (trace_scene(sc.seed) && e.phase != touch::TouchPhase::move)
        std::fprintf(stderr, "   event %s touch %d body %d %s at %.0f,%.0f,%.0f clear %.1f\n", touch::to_string(e.phase), e.touch_id, e.body_id,
                     touch::to_string(e.contact.surface), e.position_table.x() * 1e3, e.position_table.y() * 1e3, e.position_table.z() * 1e3,
                     e.contact.clearance * 1e3);
      events.push_back({i, e.touch_id, touch::to_string(e.phase), e.position_table, e.region});
      if (e.phase == touch::TouchPhase::down)
        downs.push_back({i, e.touch_id, e.body_id, e.position_table, e.contact.fingertip_table, e.contact.surface, e.contact.model_name, e.contact});
    }
    for (const auto& g : f.contacts) {
      const int k = episode_at(rs, g.hand, f.timestamp_s);
      if (k < 0 || !rs.episodes[static_cast<size_t>(k)].touches()) continue;
      // The gap along the surface's normal: the simulator's is along the finger's approach.
      const auto& hp = st.hands[static_cast<size_t>(g.hand)];
      const float gap_n = hp ? g.distance * std::abs(hp->finger_dir.normalized().dot(g.normal_table)) : -1.0f;
      gt.push_back({i, g.hand, g.touching, "episode " + std::to_string(k), g.point_table, g.region, gap_n});
      const int obj = rs.episodes[static_cast<size_t>(k)].object;
      if (g.touching && obj >= 0 && !R_first.count(k)) R_first[k] = st.T_table_object[static_cast<size_t>(obj)].linear();
    }
    // The arm's clearance over its box, from the simulator's hand (its vertices over the box).
    for (const Episode& e : rs.episodes) {
      if (e.kind != cls::arm_over || f.timestamp_s < e.start || f.timestamp_s > e.end || !st.hands[static_cast<size_t>(e.hand)]) continue;
      const Pose T_object_table = st.T_table_object[static_cast<size_t>(e.passed_object)].inverse();
      const Aabb b = sim.object_models()[static_cast<size_t>(e.passed_object)].bounds();
      for (const auto& v : sim::hand_mesh(*st.hands[static_cast<size_t>(e.hand)], sim.hand_geometry(static_cast<size_t>(e.hand))).vertices) {
        const Eigen::Vector3f q = T_object_table * v;
        if (q.x() < b.min.x() || q.x() > b.max.x() || q.y() < b.min.y() || q.y() > b.max.y()) continue;
        out.min_clearance = std::min(out.min_clearance, q.z() - b.max.z());
      }
    }
  }
  out.frames = sc.frames;
  if (!two_hand_inputs.empty()) out.two_hand_alone_ms = time_alone(two_hand_inputs, db, cam, cfg, 5);

  const touch::TouchEvalResult res = touch::evaluate_touches(gt, events);
  // The same with a down counted while the approaching fingertip is within 10 mm of the surface
  // (the hover target's boundary: the targets claim nothing of a finger nearer than that).
  touch::TouchEvalConfig gap_cfg;
  gap_cfg.early_gap = 0.01f;
  const touch::TouchEvalResult res_gap = touch::evaluate_touches(gt, events, gap_cfg);
  out.false_gap = res_gap.false_touches;
  for (size_t k = 0; k < rs.episodes.size(); ++k) {
    const Episode& e = rs.episodes[k];
    if (e.kind == "hover") {
      for (size_t g = 0; g < hover_gaps().size(); ++g) out.hover_episodes[g] += std::abs(hover_gaps()[g] - e.gap) < 1e-4f;
      continue;
    }
    if (e.kind == cls::arm_over) {
      ++out.arm_passes;
      out.design_min = std::min(out.design_min, e.arm_clearance);
      out.design_max = std::max(out.design_max, e.arm_clearance);
    }
    TouchResult t;
    t.kind = e.kind;
    t.on_object = e.object >= 0;
    const auto it = res.surfaces.find("episode " + std::to_string(k));
    if (it != res.surfaces.end() && it->second.touches > 0) {
      const touch::SurfaceScore& s = it->second;
      t.in_gt = true;
      t.detected = s.detected > 0;
      if (!s.latency_down.empty()) t.latency_down = s.latency_down.front();
      if (!s.latency_up.empty()) t.latency_up = s.latency_up.front(), t.has_up = true;
      if (!s.errors.empty()) {
        t.has_error = true;
        t.error_table = s.errors.front();
        const auto R = R_first.find(static_cast<int>(k));
        t.error_object = R != R_first.end() ? Eigen::Vector3f(R->second.transpose() * t.error_table) : t.error_table;
      }
    }
    if (const auto ig = res_gap.surfaces.find("episode " + std::to_string(k)); ig != res_gap.surfaces.end()) t.detected_gap = ig->second.detected > 0;
    out.touches.push_back(t);
  }
  // False touches: the tracked touches no ground-truth touch took (the scorer gives their ids;
  // two false touches may go down in the same frame).
  for (size_t q = 0; q < res.false_touch_ids.size(); ++q) {
    const int fr = res.false_touch_frames[q];
    const Down* pick = nullptr;
    for (const Down& d : downs)
      if (d.id == res.false_touch_ids[q]) pick = &d;
    if (pick) out.falses.push_back(attribute(rs, sim, *pick));
    if (pick && std::getenv("TOUCH_RANDOM_DEBUG")) {
      const touch::TouchContact& c = pick->contact;
      std::fprintf(stderr, "false seed %llu frame %d: %s (during %s gap %.0f mm) %s clearance %.1f mm sigma %.1f beyond %.1f mm finger %d tip %d\n",
                   static_cast<unsigned long long>(sc.seed), fr, out.falses.back().cause.c_str(), out.falses.back().during.c_str(), out.falses.back().gap * 1e3,
                   touch::to_string(c.surface), c.clearance * 1e3, c.sigma * 1e3, c.beyond * 1e3, c.has_finger, c.tip_points);
      // Where it lies against the ground truth's touches of the frames around it, and the other
      // downs of its body near it in time (a second touch, a re-down).
      for (size_t k = 0; k < rs.episodes.size(); ++k) {
        int first = -1, last = -1;
        Eigen::Vector3f p0 = Eigen::Vector3f::Zero();
        for (const auto& g : gt)
          if (g.touching && g.surface_type == "episode " + std::to_string(k)) {
            if (first < 0) first = g.frame, p0 = g.point_table;
            last = g.frame;
          }
        if (first < 0 || fr < first - 20 || fr > last + 20) continue;
        std::fprintf(stderr, "   episode %zu %s hand %d contact frames %d-%d: down at %+d, %.0f mm from the first contact\n", k, rs.episodes[k].kind.c_str(),
                     rs.episodes[k].hand, first, last, fr - first, (pick->position - p0).norm() * 1e3);
      }
      auto up_of = [&](int id) {
        int up_fr = -1;
        for (const auto& ev : events)
          if (ev.touch_id == id && ev.phase == "up") up_fr = ev.frame;
        return up_fr;
      };
      std::fprintf(stderr, "   this touch %d body %d up at %d; other downs:", pick->id, pick->body_id, up_of(pick->id));
      for (const Down& d : downs)
        if (&d != pick && std::abs(d.frame - fr) <= 30 && (d.position - pick->position).norm() < 0.1f)
          std::fprintf(stderr, " [touch %d body %d frame %d-%d %s %.0f mm away]", d.id, d.body_id, d.frame, up_of(d.id), touch::to_string(d.surface),
                       (d.position - pick->position).norm() * 1e3);
      std::fprintf(stderr, "\n");
    }
  }
  size_t ti = 0;
  for (size_t k = 0; k < rs.episodes.size(); ++k) {
    if (rs.episodes[k].kind == "hover") continue;
    const TouchResult& t = out.touches[ti++];
    if (!t.in_gt || t.detected) continue;
    const std::string cause = miss_cause(rs, static_cast<int>(k), gt, events, found);
    out.miss_causes.push_back(t.kind + "\t" + cause);
    const int obj = rs.episodes[k].object;
    if (std::getenv("TOUCH_RANDOM_DEBUG"))
      std::fprintf(stderr, "missed seed %llu: %s (%s, %.0f° down, frames %d-%d): %s\n", static_cast<unsigned long long>(sc.seed), t.kind.c_str(),
                   obj >= 0 ? sc.objects[static_cast<size_t>(obj)].model.c_str() : "table", rs.episodes[k].down_deg,
                   static_cast<int>(rs.episodes[k].start * sc.fps), static_cast<int>(rs.episodes[k].end * sc.fps), cause.c_str());
  }
  for (const Down& d : downs) out.passed_downs += d.model == "passed";
  return out;
}

std::string mm3(const Eigen::Vector3f& v, const char* fmt = "%+.1f") {
  char buf[96];
  std::string f = std::string(fmt) + " / " + fmt + " / " + fmt;
  std::snprintf(buf, sizeof buf, f.c_str(), v.x() * 1e3, v.y() * 1e3, v.z() * 1e3);
  return buf;
}

Eigen::Vector3f axis_median(const std::vector<Eigen::Vector3f>& v) {
  Eigen::Vector3f m;
  for (int a = 0; a < 3; ++a) {
    std::vector<float> x;
    for (const auto& e : v) x.push_back(e[a]);
    std::sort(x.begin(), x.end());
    m[a] = x.empty() ? 0.0f : x.size() % 2 ? x[x.size() / 2] : 0.5f * (x[x.size() / 2 - 1] + x[x.size() / 2]);
  }
  return m;
}

Eigen::Vector3f axis_sigma(const std::vector<Eigen::Vector3f>& v) {
  if (v.size() < 2) return Eigen::Vector3f::Zero();
  Eigen::Vector3f mean = Eigen::Vector3f::Zero(), s = Eigen::Vector3f::Zero();
  for (const auto& e : v) mean += e;
  mean /= static_cast<float>(v.size());
  for (const auto& e : v) s += (e - mean).cwiseAbs2();
  return (s / static_cast<float>(v.size() - 1)).cwiseSqrt();
}

const char* verdict(bool ok) { return ok ? "pass" : "**FAIL**"; }

}  // namespace

int run_random_bench(const std::string& work) {
  RandomBenchConfig cfg;
  if (const char* s = std::getenv("TOUCH_RANDOM_SCENES")) cfg.scenes = std::atoi(s);
  if (const char* s = std::getenv("TOUCH_RANDOM_SEED")) cfg.seed = std::strtoull(s, nullptr, 10);
  if (const char* s = std::getenv("TOUCH_RANDOM_NOISE")) cfg.noise = s;
  if (const char* s = std::getenv("TOUCH_RANDOM_HAND")) cfg.hand_shape = s;
  cfg.models_dir = std::getenv("TOUCH_RANDOM_MODELS") ? std::getenv("TOUCH_RANDOM_MODELS") : FLOWPUT_SHARED_DATA_DIR "/models";
  cfg.work_dir = std::filesystem::path(work) / "touch_random_meshes";
  const int threads = std::max(1, std::getenv("TOUCH_RANDOM_THREADS") ? std::atoi(std::getenv("TOUCH_RANDOM_THREADS")) : 2);
  const timespec w0 = [] {
    timespec t{};
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t;
  }();
  std::vector<RandomScene> scenes = generate_scenes(cfg);
  // TOUCH_RANDOM_TRACE=SEED: that scene alone, traced frame by frame (development).
  if (const char* s = std::getenv("TOUCH_RANDOM_TRACE")) {
    std::erase_if(scenes, [&](const RandomScene& rs) { return rs.scenario.seed != std::strtoull(s, nullptr, 10); });
    for (const RandomScene& rs : scenes)
      for (const Episode& e : rs.episodes)
        std::fprintf(stderr, "episode: hand %d %s gap %.0f mm, %.2f-%.2f s (frames %d-%d)\n", e.hand, e.kind.c_str(), e.gap * 1e3, e.start, e.end,
                     static_cast<int>(e.start * rs.scenario.fps), static_cast<int>(e.end * rs.scenario.fps));
  }
  std::vector<SceneResult> results(scenes.size());
  std::atomic<size_t> next{0};
  std::mutex log;
  auto worker = [&] {
    while (true) {
      const size_t i = next++;
      if (i >= scenes.size()) return;
      results[i] = run_scene(scenes[i]);
      std::lock_guard<std::mutex> lock(log);
      std::fprintf(stderr, "touch_bench random: scene %zu of %zu\n", i + 1, scenes.size());
    }
  };
  std::vector<std::thread> pool;
  for (int k = 0; k < threads; ++k) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  timespec w1{};
  clock_gettime(CLOCK_MONOTONIC, &w1);
  const double wall_s = static_cast<double>(w1.tv_sec - w0.tv_sec) + 1e-9 * static_cast<double>(w1.tv_nsec - w0.tv_nsec);

  // Per class.
  std::map<std::string, std::vector<TouchResult>> by_class;
  std::vector<FalseTouch> falses;
  double presence_s = 0;
  int hovers[4] = {0, 0, 0, 0}, passes = 0, passed_downs = 0, frames = 0, hands = 0, two_hand_scenes = 0;
  float min_clear = 1, design_lo = 1, design_hi = 0, w_lo = 1, w_hi = 0;
  std::vector<double> two_ms, two_alone;
  for (size_t i = 0; i < results.size(); ++i) {
    const SceneResult& r = results[i];
    for (const auto& t : r.touches) by_class[t.kind].push_back(t);
    falses.insert(falses.end(), r.falses.begin(), r.falses.end());
    presence_s += r.presence_s;
    for (int g = 0; g < 4; ++g) hovers[g] += r.hover_episodes[g];
    passes += r.arm_passes;
    passed_downs += r.passed_downs;
    if (r.arm_passes) {
      min_clear = std::min(min_clear, r.min_clearance);
      design_lo = std::min(design_lo, r.design_min);
      design_hi = std::max(design_hi, r.design_max);
    }
    frames += r.frames;
    hands += static_cast<int>(r.finger_widths.size());
    two_hand_scenes += r.finger_widths.size() > 1;
    for (const float w : r.finger_widths) w_lo = std::min(w_lo, w), w_hi = std::max(w_hi, w);
    two_ms.insert(two_ms.end(), r.two_hand_ms.begin(), r.two_hand_ms.end());
    two_alone.insert(two_alone.end(), r.two_hand_alone_ms.begin(), r.two_hand_alone_ms.end());
  }
  const double minutes = presence_s / 60;
  int n_touches = 0;
  for (const auto& [k, v] : by_class) n_touches += static_cast<int>(v.size());

  std::ostringstream md;
  char buf[2048];
  md << "## Random touch benchmark (issue 19)\n\n"
     << "`bench/touch/touch_bench WORK random` ([TOUCH.md](TOUCH.md#random-touch-benchmark)): " << scenes.size() << " random scenes (seed " << cfg.seed
     << "), " << n_touches << " touches and " << (hovers[0] + hovers[1] + hovers[2] + hovers[3]) << " hovers by " << hands << " hands (" << two_hand_scenes
     << " scenes with two hands at once), from all four table edges, approach 20–70° below the horizontal; simulated "
     << (cfg.hand_shape == "finger" ? "fingers " : "capsule fingers ")
     << std::lround(w_lo * 1e3 * 10) / 10.0 << "–" << std::lround(w_hi * 1e3 * 10) / 10.0 << " mm wide" << (cfg.hand_shape == "finger" ? " (bent, tapered, flattened, with a nail)" : "") << "; noise: "
     << (cfg.noise.empty() ? "the default Kinect v2 model" : "`" + cfg.noise + "`") << ". " << frames << " frames, " << std::lround(wall_s) << " s wall on "
     << threads << " threads. Scored by `touch::evaluate_touches` against the simulator's contact ground truth (a down from 3 frames before "
        "contact to its last frame, within 3 cm).\n\n"
     << "Error: per touch the mean over its frames in contact of reported − true (table frame); *object frame*: the same error in the "
        "touched object's axes at the first contact (table touches: the table's). Median and σ per axis over the detected touches.\n\n"
     << "| class | touches | detected | contact → down [frames] median / p90 / max | lift-off → up median / p90 | error, table frame: median x/y/z [mm] | "
        "σ x/y/z [mm] | object frame: median x/y/z [mm] | σ x/y/z [mm] | ≥ 99 % detected | down ≤ 2 (p90), median ≤ 1 | median ≤ 3, σ ≤ 2 mm |\n"
     << "|---|---:|---:|---|---|---|---|---|---|---|---|---|\n";
  int all_n = 0, all_det = 0;
  std::vector<int> all_down;
  for (const std::string& k : touch_classes()) {
    const auto it = by_class.find(k);
    if (it == by_class.end()) {
      md << "| " << k << " | 0 | | | | | | | | | | |\n";
      continue;
    }
    const auto& v = it->second;
    int det = 0;
    std::vector<int> down, up;
    std::vector<Eigen::Vector3f> et, eo;
    for (const auto& t : v) {
      if (!t.detected) continue;
      ++det;
      down.push_back(t.latency_down);
      if (t.has_up) up.push_back(t.latency_up);
      if (t.has_error) et.push_back(t.error_table), eo.push_back(t.error_object);
    }
    all_n += static_cast<int>(v.size());
    all_det += det;
    all_down.insert(all_down.end(), down.begin(), down.end());
    const double rate = v.empty() ? 0 : 100.0 * det / static_cast<double>(v.size());
    const Eigen::Vector3f mt = axis_median(et), st = axis_sigma(et), mo = axis_median(eo), so = axis_sigma(eo);
    const int d50 = down.empty() ? 0 : percentile(down, 0.5), d90 = percentile(down, 0.9), dmax = down.empty() ? 0 : *std::max_element(down.begin(), down.end());
    const bool det_ok = rate >= 99.0, lat_ok = !down.empty() && d90 <= 2 && d50 <= 1;
    const bool err_ok = !et.empty() && mt.cwiseAbs().maxCoeff() <= 0.003f && st.maxCoeff() <= 0.002f && mo.cwiseAbs().maxCoeff() <= 0.003f &&
                        so.maxCoeff() <= 0.002f;
    std::snprintf(buf, sizeof buf, "| %s | %zu | %d (%.1f %%) | %d / %d / %d | %d / %d | %s | %s | %s | %s | %s | %s | %s |\n", k.c_str(), v.size(), det, rate,
                  d50, d90, dmax, up.empty() ? 0 : percentile(up, 0.5), percentile(up, 0.9), mm3(mt).c_str(), mm3(st, "%.1f").c_str(), mm3(mo).c_str(),
                  mm3(so, "%.1f").c_str(), verdict(det_ok), verdict(lat_ok), verdict(err_ok));
    md << buf;
  }
  std::snprintf(buf, sizeof buf, "| **all** | %d | %d (%.1f %%) | %d / %d / %d | | | | | | %s | %s | |\n", all_n, all_det,
                all_n ? 100.0 * all_det / all_n : 0.0, percentile(all_down, 0.5), percentile(all_down, 0.9),
                all_down.empty() ? 0 : *std::max_element(all_down.begin(), all_down.end()), verdict(all_n && 100.0 * all_det / all_n >= 99.0),
                verdict(!all_down.empty() && percentile(all_down, 0.9) <= 2 && percentile(all_down, 0.5) <= 1));
  md << buf;
  {
    int det_gap = 0, false_gap = 0;
    for (const auto& [k, v] : by_class)
      for (const auto& t : v) det_gap += t.detected_gap;
    for (const SceneResult& r : results) false_gap += r.false_gap;
    std::snprintf(buf, sizeof buf,
                  "\nWith a down counted while the approaching fingertip is within 10 mm of the surface (along its normal; "
                  "`TouchEvalConfig::early_gap`, the hover target's boundary), not only from 3 frames before the contact: %d of %d detected "
                  "(%.1f %%), %d false touches (%.2f per minute).\n",
                  det_gap, all_n, all_n ? 100.0 * det_gap / all_n : 0.0, false_gap, presence_s > 0 ? false_gap / (presence_s / 60) : 0.0);
    md << buf;
  }

  // Missed touches by cause (miss_cause), per class.
  std::map<std::string, std::map<std::string, int>> misses;  // cause -> class -> count
  for (const SceneResult& r : results)
    for (const std::string& m : r.miss_causes) {
      const size_t tab = m.find('\t');
      ++misses[cause_kind(m.substr(tab + 1))][m.substr(0, tab)];
    }
  md << "\n### Missed touches by cause\n\nPer missed touch, from what the frames in contact found (`miss_cause` in `bench/touch/random_bench.cpp`; "
        "`TOUCH_RANDOM_DEBUG=1` prints each with its scene and numbers).\n\n| cause | missed | by class |\n|---|---:|---|\n";
  for (const auto& [cause, by] : misses) {
    int n = 0;
    std::string list;
    for (const auto& [k, c] : by) n += c, list += (list.empty() ? "" : ", ") + k + " " + std::to_string(c);
    md << "| " << cause << " | " << n << " | " << list << " |\n";
  }

  // False touches.
  std::map<std::string, int> by_cause;
  int hover_false[4] = {0, 0, 0, 0};
  for (const auto& f : falses) {
    ++by_cause[f.cause];
    if (f.cause == "hover")
      for (size_t g = 0; g < hover_gaps().size(); ++g) hover_false[g] += std::abs(hover_gaps()[g] - f.gap) < 1e-4f;
  }
  const double per_min = minutes > 0 ? static_cast<double>(falses.size()) / minutes : 0;
  std::snprintf(buf, sizeof buf,
                "\n### False touches\n\n%zu false touches (tracked touches no ground-truth touch took) in %.1f minutes of hand presence (frames with a hand in "
                "view): **%.2f per minute** — target ≤ 0.5: %s. Cause: the hand part nearest to the contact's estimated fingertip centre at the down "
                "(the simulator's hands at that time).\n\n| cause | false touches | per minute of hand presence |\n|---|---:|---:|\n",
                falses.size(), minutes, per_min, verdict(per_min <= 0.5));
  md << buf;
  for (const char* c : {"hover", "arm over an object", "palm", "curled fingers", "flying pixels (no hand part within 3 cm)", "fingertip: a second or misplaced touch",
                        "arm (over the table)"}) {
    const int n = by_cause.count(c) ? by_cause.at(c) : 0;
    std::snprintf(buf, sizeof buf, "| %s | %d | %.2f |\n", c, n, minutes > 0 ? n / minutes : 0.0);
    md << buf;
  }
  md << "\n| hover height | hovers | counted as a touch | target |\n|---|---:|---:|---|\n";
  for (size_t g = 0; g < hover_gaps().size(); ++g) {
    std::snprintf(buf, sizeof buf, "| %.0f mm | %d | %d | %s |\n", hover_gaps()[g] * 1e3, hovers[g], hover_false[g],
                  hover_gaps()[g] >= 0.0099f ? (hover_false[g] == 0 ? "none: pass" : "none: **FAIL**") : "—");
    md << buf;
  }
  std::snprintf(buf, sizeof buf,
                "\nArms passing over a box (%d passes; the box's top %.0f–%.0f mm under the hand at contact, the lowest the simulator's hand came "
                "over it during the touch %.1f mm): %d touch(es) on the boxes — target none: %s.\n",
                passes, passes ? design_lo * 1e3 : 0.0, design_hi * 1e3, passes ? min_clear * 1e3 : 0.0, passed_downs, verdict(passed_downs == 0));
  md << buf;
  const double t_loop = percentile(two_ms, 0.5), t_alone = percentile(two_alone, 0.5);
  std::snprintf(buf, sizeof buf,
                "\n### Time\n\n| touch detection + tracking, two hands in view [ms CPU] | median | p90 | target |\n|---|---:|---:|---|\n"
                "| alone (5 passes over up to 60 recorded frames per scene) | %.3f | %.3f | ≤ 0.3: %s |\n| inside the frame loop (cold caches) | %.3f | %.3f | |\n",
                t_alone, percentile(two_alone, 0.9), verdict(t_alone <= 0.3), t_loop, percentile(two_ms, 0.9));
  md << buf;
  std::ofstream(work + "/touch_random.md") << md.str();
  std::fputs(md.str().c_str(), stdout);
  return 0;
}

}  // namespace flowput::touchbench
