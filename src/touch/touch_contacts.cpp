#include "touch/touch_contacts.hpp"

#include "touch/config_check.hpp"
#include "core/error.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <unordered_map>

namespace flowput::touch {

float DepthSigmaTable::operator()(float z) const {
  if (samples.empty()) throw std::invalid_argument("DepthSigmaTable: no samples");
  if (z <= samples.front().x()) return samples.front().y();
  for (size_t i = 1; i < samples.size(); ++i)
    if (z <= samples[i].x()) {
      const Eigen::Vector2f& a = samples[i - 1];
      const Eigen::Vector2f& b = samples[i];
      const float t = b.x() > a.x() ? (z - a.x()) / (b.x() - a.x()) : 1.0f;
      return a.y() + t * (b.y() - a.y());
    }
  return samples.back().y();
}

void check_config(const ContactConfig& cfg, const std::string& where) {
  auto positive = [&](float v, const char* key, const char* unit) { config_check::positive(v, where, key, unit); };
  auto non_negative = [&](float v, const char* key, const char* unit) { config_check::non_negative(v, where, key, unit); };
  positive(cfg.fingertip_radius, "fingertip_radius", "metres");
  positive(cfg.area_distance, "area_distance", "metres");
  positive(cfg.area_link, "area_link", "metres");
  positive(cfg.attach_distance, "attach_distance", "metres");
  positive(cfg.finger_length, "finger_length", "metres");
  positive(cfg.max_tip_extent, "max_tip_extent", "metres");
  positive(cfg.capsule_points_radius, "capsule_points_radius", "metres");
  positive(cfg.capsule_max_shift, "capsule_max_shift", "metres");
  positive(cfg.incidence_gain, "incidence_gain", "(a factor)");
  positive(cfg.explain_sigmas, "explain_sigmas", "σ");
  positive(cfg.max_tip_area, "max_tip_area", "m²");
  positive(cfg.end_radius, "end_radius", "metres");
  non_negative(cfg.min_tip_area, "min_tip_area", "m²");
  non_negative(cfg.capsule_radius, "capsule_radius", "metres (0: fingertip_radius)");
  non_negative(cfg.sibling_distance, "sibling_distance", "metres");
  non_negative(cfg.compete_distance, "compete_distance", "metres");
  non_negative(cfg.end_beyond, "end_beyond", "metres");
  non_negative(cfg.end_object_band, "end_object_band", "metres");
  non_negative(cfg.end_held_lift, "end_held_lift", "metres");
  non_negative(cfg.concave_curvature, "concave_curvature", "(curvature × fingertip radius)");
  if (cfg.max_tip_area < cfg.min_tip_area)
    throw InputError(where + ": max_tip_area", "must not be below min_tip_area (" + std::to_string(cfg.max_tip_area) + " < " + std::to_string(cfg.min_tip_area) + " m²)");
  if (cfg.min_finger_elongation < 1) throw InputError(where + ": min_finger_elongation", "must be at least 1 (largest / second extent)");
  if (cfg.end_min_points < 1) throw InputError(where + ": end_min_points", "must be at least 1");
  if (cfg.capsule_iterations < 0) throw InputError(where + ": capsule_iterations", "must not be negative");
  if (cfg.clearance_rank < 0) throw InputError(where + ": clearance_rank", "must not be negative");
  if (cfg.side_view_cos < 0 || cfg.side_view_cos > 1) throw InputError(where + ": side_view_cos", "must lie in 0..1");
  if (!(cfg.min_footprint_sin > 0) || cfg.min_footprint_sin > 1) throw InputError(where + ": min_footprint_sin", "must lie in (0, 1]");
  if (cfg.sigma.samples.empty()) throw InputError(where + ": sigma", "the depth noise table is empty");
  for (size_t i = 0; i < cfg.sigma.samples.size(); ++i) {
    const Eigen::Vector2f& q = cfg.sigma.samples[i];
    if (!(q.y() > 0) || !(q.x() > 0) || !q.allFinite())
      throw InputError(where + ": sigma[" + std::to_string(i) + "]", "range and σ must be positive metres");
    if (i > 0 && !(q.x() > cfg.sigma.samples[i - 1].x()))
      throw InputError(where + ": sigma[" + std::to_string(i) + "]", "ranges must increase");
  }
}

const char* to_string(SurfaceKind k) { return k == SurfaceKind::table ? "table" : "object"; }

ContactCamera ContactCamera::from(const CameraModel& camera, const Pose& T_table_camera) {
  ContactCamera c;
  c.position_table = T_table_camera.translation();
  c.focal_px = static_cast<float>(0.5 * (camera.fx + camera.fy));
  return c;
}

namespace {

// Points hashed into cubic cells of `cell` metres, for radius queries up to `cell`.
class Grid {
 public:
  Grid(float cell, const std::vector<Eigen::Vector3f>& pts, const std::vector<int>& which) : cell_(cell), pts_(pts) {
    for (int i : which) cells_[key(cell_of(pts[static_cast<size_t>(i)]))].push_back(i);
  }
  template <typename F>
  void near(const Eigen::Vector3f& p, float radius, F&& f) const {
    const Eigen::Vector3i c = cell_of(p);
    const float r2 = radius * radius;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = cells_.find(key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (int j : it->second)
            if ((pts_[static_cast<size_t>(j)] - p).squaredNorm() <= r2) f(j);
        }
  }

 private:
  Eigen::Vector3i cell_of(const Eigen::Vector3f& p) const { return (p / cell_).array().floor().cast<int>(); }
  static long long key(const Eigen::Vector3i& c) {
    return (static_cast<long long>(c.x() & 0x1fffff) << 42) | (static_cast<long long>(c.y() & 0x1fffff) << 21) |
           static_cast<long long>(c.z() & 0x1fffff);
  }
  float cell_;
  const std::vector<Eigen::Vector3f>& pts_;
  std::unordered_map<long long, std::vector<int>> cells_;
};

int find_root(std::vector<int>& parent, int i) {
  while (parent[static_cast<size_t>(i)] != i) {
    parent[static_cast<size_t>(i)] = parent[static_cast<size_t>(parent[static_cast<size_t>(i)])];
    i = parent[static_cast<size_t>(i)];
  }
  return i;
}

// Where one body point is relative to the surfaces: its nearest candidate surface (-1 table,
// else an index into the live objects) and the distance, or explained / free.
struct PointClass {
  enum Kind { free, candidate, explained } kind = free;
  int surface = -1;
  float distance = 0;
  // Its distance to the table, and to the nearest live object it is not explained by (-1: none).
  float table_distance = 0;
  int object = -1;
  float object_distance = std::numeric_limits<float>::infinity();
  float to(int s) const { return s < 0 ? table_distance : s == object ? object_distance : std::numeric_limits<float>::infinity(); }
};

// The finger's axis near `centre`: the principal axis of the hand's points within
// cfg.finger_length, pointing at the centre, where they are clearly elongated.
struct FingerAxis {
  bool ok = false;
  Eigen::Vector3f dir = Eigen::Vector3f::Zero(), tip = Eigen::Vector3f::Zero();
};
FingerAxis finger_axis(const std::vector<Eigen::Vector3f>& hand, const Eigen::Vector3f& centre, const ContactConfig& cfg) {
  FingerAxis fa;
  thread_local std::vector<Eigen::Vector3f> near_pts;
  near_pts.clear();
  const float fl2 = cfg.finger_length * cfg.finger_length;
  for (const auto& p : hand)
    if ((p - centre).squaredNorm() <= fl2) near_pts.push_back(p);
  if (near_pts.size() < 10) return fa;
  Eigen::Vector3f mean = Eigen::Vector3f::Zero();
  for (const auto& p : near_pts) mean += p;
  mean /= static_cast<float>(near_pts.size());
  Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
  for (const auto& p : near_pts) cov += (p - mean) * (p - mean).transpose();
  cov /= static_cast<float>(near_pts.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> es(cov);
  const float l1 = std::max(es.eigenvalues()(2), 0.0f), l2 = std::max(es.eigenvalues()(1), 1e-12f);
  Eigen::Vector3f dir = es.eigenvectors().col(2);
  if (dir.dot(centre - mean) < 0) dir = -dir;
  if (std::sqrt(l1 / l2) < cfg.min_finger_elongation) return fa;
  float s_max = -std::numeric_limits<float>::infinity();
  for (const auto& p : near_pts) s_max = std::max(s_max, (p - mean).dot(dir));
  fa.ok = true;
  fa.dir = dir;
  fa.tip = mean + s_max * dir;
  return fa;
}

// The area the tip points `tip` (indices into pts) cover on the finger: per point its pixel's
// footprint at its range, (range / focal)², over the sine of the angle between its view ray and
// the finger's axis (at least cfg.min_footprint_sin; no axis: 1) — the finger's length seen
// foreshortened along the view.
float footprint_area(const std::vector<Eigen::Vector3f>& pts, const std::vector<int>& tip, const FingerAxis& fa, const ContactCamera& camera,
                     const ContactConfig& cfg) {
  const float min_sin = std::clamp(cfg.min_footprint_sin, 1e-3f, 1.0f);
  double area = 0;
  for (int i : tip) {
    const Eigen::Vector3f ray = pts[static_cast<size_t>(i)] - camera.position_table;
    const float range = ray.norm();
    const float pixel = range / camera.focal_px;  // metres a pixel covers face-on at that range
    float sin_a = 1;
    if (fa.ok && range > 0) sin_a = std::max(ray.cross(fa.dir).norm() / range, min_sin);
    area += static_cast<double>(pixel * pixel / sin_a);
  }
  return static_cast<float>(area);
}

struct LiveObject {
  const perception::TrackedObject* track;
  const perception::ObjectModel* model;
  Pose T_object_table;
  Aabb box;  // model bounds grown by area_distance, object frame
};

bool in_box(const Aabb& b, const Eigen::Vector3f& p) { return (p.array() >= b.min.array()).all() && (p.array() <= b.max.array()).all(); }

// Signed distance of p (object frame) to the model surface: point-to-plane at the nearest sample
// when it is close (the samples are 2 mm apart), else point-to-point with the sign of the plane.
float model_distance(const perception::ObjectModel& m, const Eigen::Vector3f& p, int* sample) {
  const perception::NearestResult nr = m.nearest_fast(p);
  if (nr.index < 0) return std::numeric_limits<float>::infinity();
  *sample = nr.index;
  const Eigen::Vector3f& q = m.tracking().points[static_cast<size_t>(nr.index)];
  const Eigen::Vector3f& n = m.tracking().normals[static_cast<size_t>(nr.index)];
  const float plane = (p - q).dot(n);
  if (nr.distance < 0.004f) return plane;
  return plane >= 0 ? nr.distance : -nr.distance;
}

// The tracking-cloud sample under c along the view (v: unit, object frame, towards the camera):
// from the sample nearest to c, a few steps of "where the line through c along v meets this
// sample's tangent plane, and the sample nearest to that" (nearest_fast: a grid walk each). -1
// when the model has no samples.
int sample_under(const perception::ObjectModel& m, const Eigen::Vector3f& c, const Eigen::Vector3f& v) {
  const auto& pts = m.tracking().points;
  const auto& nrm = m.tracking().normals;
  int k = m.nearest_fast(c).index;
  for (int it = 0; it < 4 && k >= 0; ++it) {
    const Eigen::Vector3f& q = pts[static_cast<size_t>(k)];
    const Eigen::Vector3f& n = nrm[static_cast<size_t>(k)];
    const float vn = v.dot(n);
    if (vn < 0.2f) break;  // a steep sample: the line runs along it
    const Eigen::Vector3f hit = c - v * ((c - q).dot(n) / vn);
    const int next = m.nearest_fast(hit).index;
    if (next == k || next < 0) break;
    k = next;
  }
  return k;
}

// Metres from c along the unit direction d (both table frame) to the first surface point of the
// object, or +infinity when the ray meets none within max_s: the ray clipped to the model's
// bounds, then sphere tracing on model_distance (a step of the distance less the samples'
// spacing: the nearest sample's distance exceeds the surface's by up to about that much).
float object_along(const LiveObject& lo, const Eigen::Vector3f& c, const Eigen::Vector3f& d, float max_s) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  const Eigen::Vector3f o = lo.T_object_table * c;
  const Eigen::Vector3f v = lo.T_object_table.linear() * d;
  const Aabb b = lo.model->bounds();
  float s0 = 0, s1 = max_s;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(v[k]) < 1e-9f) {
      if (o[k] < b.min[k] || o[k] > b.max[k]) return kInf;
      continue;
    }
    float a = (b.min[k] - o[k]) / v[k], e = (b.max[k] - o[k]) / v[k];
    if (a > e) std::swap(a, e);
    s0 = std::max(s0, a);
    s1 = std::min(s1, e);
  }
  if (s0 > s1) return kInf;
  constexpr float kHit = 0.001f, kSpacing = 0.0015f, kMinStep = 0.0005f;
  for (float s = s0; s <= s1;) {
    int sample = -1;
    const float dist = model_distance(*lo.model, o + s * v, &sample);
    if (dist < kHit) return s;  // on the surface, or inside
    s += std::max(dist - kSpacing, kMinStep);
  }
  return kInf;
}

// Metres from c along d to the table plane (z = 0), +infinity when d does not point down.
float table_along(const Eigen::Vector3f& c, const Eigen::Vector3f& d) {
  if (d.z() > -1e-3f) return std::numeric_limits<float>::infinity();
  return std::max(c.z(), 0.0f) / -d.z();
}

// Step 7 of find_contacts on one body's contacts [first, end): the table and an object compete
// for a fingertip, and the surface nearer along the finger's direction (from the fingertip's
// estimated centre) wins.
//  - A table contact whose finger meets an object before the table is dropped: a finger on (or
//    heading into) a side a few millimetres above the table, whose points nearer the table than
//    the side form an area of their own.
//  - An object contact of a finger that meets the table first is dropped when a table contact
//    of the same body lies within compete_distance: a finger on the table just in front of a
//    low side, whose front points are nearer the side.
// Contacts without a measured finger direction are kept (step 8 may still drop them).
void compete_along_finger(const std::vector<LiveObject>& live, size_t first, const ContactConfig& cfg, ContactResult& out) {
  std::vector<TouchContact>& cs = out.contacts;
  std::vector<char> drop(cs.size() - first, 0);
  for (size_t a = first; a < cs.size(); ++a) {
    const TouchContact& t = cs[a];
    if (t.surface != SurfaceKind::table || !t.has_finger) continue;
    const float s_table = table_along(t.fingertip_table, t.finger_dir);
    for (const LiveObject& lo : live)
      if (object_along(lo, t.fingertip_table, t.finger_dir, s_table) < s_table) {
        drop[a - first] = 1;
        break;
      }
  }
  for (size_t a = first; a < cs.size(); ++a) {
    const TouchContact& o = cs[a];
    if (o.surface != SurfaceKind::object || !o.has_finger) continue;
    bool competes = false;
    for (size_t b = first; b < cs.size() && !competes; ++b)
      competes = cs[b].surface == SurfaceKind::table && (cs[b].fingertip_table - o.fingertip_table).norm() <= cfg.compete_distance;
    if (!competes) continue;
    const float s_table = table_along(o.fingertip_table, o.finger_dir);
    if (!std::isfinite(s_table)) continue;
    for (const LiveObject& lo : live)
      if (lo.track->id == o.object_id && object_along(lo, o.fingertip_table, o.finger_dir, s_table) >= s_table) drop[a - first] = 1;
  }
  size_t w = first;
  for (size_t a = first; a < cs.size(); ++a) {
    if (drop[a - first]) {
      ++out.stats.rejected_behind_surface;
      continue;
    }
    if (w != a) cs[w] = std::move(cs[a]);
    ++w;
  }
  cs.resize(w);
}

// The centroid of a body's points (every k-th: 500 of them are enough).
Eigen::Vector3f body_centroid(const std::vector<Eigen::Vector3f>& pts) {
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
  int nc = 0;
  const size_t step = std::max<size_t>(1, pts.size() / 500);
  for (size_t i = 0; i < pts.size(); i += step)
    if (pts[i].allFinite()) centroid += pts[i], ++nc;
  return centroid / static_cast<float>(std::max(nc, 1));
}

// How far the body reaches on ahead of c along the unit direction u: the end_min_points-th
// largest (p − c)·u over the body's points within end_radius of c that `skip` does not set
// aside; 0 when fewer lie ahead.
float reach_beyond(const std::vector<Eigen::Vector3f>& pts, const std::vector<char>& skip, const Eigen::Vector3f& c, const Eigen::Vector3f& u,
                   const ContactConfig& cfg) {
  const size_t k = static_cast<size_t>(std::max(cfg.end_min_points, 1));
  thread_local std::vector<float> top;  // the k largest so far, a min-heap
  top.clear();
  const float r2 = cfg.end_radius * cfg.end_radius;
  for (size_t i = 0; i < pts.size(); ++i) {
    if (skip[i]) continue;
    const Eigen::Vector3f d = pts[i] - c;
    if (!(d.squaredNorm() <= r2)) continue;
    const float b = d.dot(u);
    if (b <= 0) continue;
    if (top.size() < k) {
      top.push_back(b);
      std::push_heap(top.begin(), top.end(), std::greater<>());
    } else if (b > top.front()) {
      std::pop_heap(top.begin(), top.end(), std::greater<>());
      top.back() = b;
      std::push_heap(top.begin(), top.end(), std::greater<>());
    }
  }
  return top.size() < k ? 0.0f : top.front();
}

// Step 9 of find_contacts on one body's contacts [first, end): a contact is kept where the body
// ends — the body reaches no farther than end_beyond ahead of its fingertip along the direction
// from the body's centroid to it in plan view (reach_beyond; `skip` marks the objects' points).
void keep_body_ends(const std::vector<Eigen::Vector3f>& pts, const std::vector<char>& skip, const Eigen::Vector3f& centroid,
                    const std::vector<LiveObject>& live, size_t first, const ContactConfig& cfg, ContactResult& out) {
  std::vector<TouchContact>& cs = out.contacts;
  size_t w = first;
  for (size_t a = first; a < cs.size(); ++a) {
    // Ahead in plan view: an arm rises steeply to the camera's border, and a direction tilted
    // down with it would put a knuckle's own finger beside rather than ahead of it.
    Eigen::Vector3f to_tip = cs[a].fingertip_table - centroid;
    if (to_tip.head<2>().norm() > 0.01f) to_tip.z() = 0;
    const float len = to_tip.norm();
    // A held object is in a hand: that hand merges with the touching one into one body and lies
    // across the object, ahead of the finger (the test is left out there).
    // Held and lifted: its posed bounds clear the table by more than a centimetre (a box an arm
    // passes over can be reported held while it rests on the table).
    bool on_held = false;
    for (const LiveObject& lo : live) {
      if (cs[a].surface != SurfaceKind::object || lo.track->id != cs[a].object_id || !lo.track->held) continue;
      const Aabb b = lo.model->bounds();
      float low = std::numeric_limits<float>::infinity();
      for (int corner = 0; corner < 8; ++corner)
        low = std::min(low, (lo.track->T_table_object * Eigen::Vector3f((corner & 1) ? b.max.x() : b.min.x(), (corner & 2) ? b.max.y() : b.min.y(),
                                                                        (corner & 4) ? b.max.z() : b.min.z())).z());
      on_held = low > cfg.end_held_lift;
    }
    cs[a].beyond = len > 1e-6f && !on_held ? reach_beyond(pts, skip, cs[a].fingertip_table, to_tip / len, cfg) : 0.0f;
    if (cs[a].beyond > cfg.end_beyond) {
      ++out.stats.rejected_not_end;
      continue;
    }
    if (w != a) cs[w] = std::move(cs[a]);
    ++w;
  }
  cs.resize(w);
}

}  // namespace

int sample_normal_through(const perception::ObjectModel& m, const Eigen::Vector3f& c, int iterations) {
  const auto& pts = m.tracking().points;
  const auto& nrm = m.tracking().normals;
  int k = m.nearest_fast(c).index;
  for (int it = 0; it < iterations && k >= 0; ++it) {
    const Eigen::Vector3f& q = pts[static_cast<size_t>(k)];
    const Eigen::Vector3f& n = nrm[static_cast<size_t>(k)];
    const Eigen::Vector3f foot = c - (c - q).dot(n) * n;  // c's foot on this sample's tangent plane
    const int next = m.nearest_fast(foot).index;
    if (next == k || next < 0) break;
    k = next;
  }
  return k;
}

namespace {

// The surface's mean curvature (1/m; > 0 convex, < 0 concave) at sample q, `radius` around it:
// the divergence of the normals over the tangent plane from four probes at ±radius along two
// tangent directions (the nearest sample to each), (n_i − n_q)·t_i / |t_i|² averaged with weight
// |t_i|² (t_i: probe sample's offset in q's tangent plane), halved.
float mean_curvature(const perception::ObjectModel& m, int q, float radius) {
  const auto& pts = m.tracking().points;
  const auto& nrm = m.tracking().normals;
  const Eigen::Vector3f& p0 = pts[static_cast<size_t>(q)];
  const Eigen::Vector3f& n0 = nrm[static_cast<size_t>(q)];
  const Eigen::Vector3f t1 = n0.unitOrthogonal(), t2 = n0.cross(t1);
  double num = 0, den = 0;
  for (const Eigen::Vector3f& dir : {t1, Eigen::Vector3f(-t1), t2, Eigen::Vector3f(-t2)}) {
    const int k = m.nearest_fast(p0 + radius * dir).index;
    if (k < 0 || nrm[static_cast<size_t>(k)].dot(n0) <= 0.3f) continue;
    const Eigen::Vector3f d = pts[static_cast<size_t>(k)] - p0;
    const Eigen::Vector3f t = d - d.dot(n0) * n0;
    num += (nrm[static_cast<size_t>(k)] - n0).dot(t);
    den += t.squaredNorm();
  }
  return den > 0 ? static_cast<float>(0.5 * num / den) : 0.0f;
}

}  // namespace

FingertipFit fit_fingertip(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3f& start, const Eigen::Vector3f& dir, float radius,
                           int iterations, float huber, float max_shift, bool fit_radius) {
  FingertipFit fit;
  fit.centre = start;
  fit.points = static_cast<int>(points.size());
  if (points.size() < 6) return fit;
  const Eigen::Vector3f d = dir.normalized();
  Eigen::Vector3f c = start;
  // The vector from the capsule's axis (the centre for points beyond it along d) to p.
  auto offset = [&](const Eigen::Vector3f& p, const Eigen::Vector3f& centre, bool* cap) {
    const Eigen::Vector3f q = p - centre;
    const float s = q.dot(d);
    *cap = s > 0;
    return *cap ? q : Eigen::Vector3f(q - s * d);
  };
  float r = radius;
  for (int it = 0; it < iterations; ++it) {
    // Parameters: the centre, and the radius when fit_radius (d residual / d radius = −1).
    Eigen::Matrix4d H = Eigen::Matrix4d::Zero();
    Eigen::Vector4d g = Eigen::Vector4d::Zero();
    for (const Eigen::Vector3f& p : points) {
      bool cap = false;
      const Eigen::Vector3f u = offset(p, c, &cap);
      const float n = u.norm();
      if (n < 1e-6f) continue;
      const float e = n - r;
      const float w = std::abs(e) <= huber ? 1.0f : huber / std::abs(e);
      Eigen::Vector4d J;
      J << -(u / n).cast<double>(), -1.0;  // d(distance − radius)/d(centre, radius)
      H += w * J * J.transpose();
      g += w * J * e;
    }
    if (!fit_radius) H.row(3).setZero(), H.col(3).setZero(), g(3) = 0, H(3, 3) = 1;
    // A little damping: without cap points nothing fixes the centre along the finger.
    H += 1e-3 * (H.trace() / 4 + 1e-9) * Eigen::Matrix4d::Identity();
    const Eigen::LDLT<Eigen::Matrix4d> ldlt(H);
    if (ldlt.info() != Eigen::Success) return fit;
    const Eigen::Vector4d step = ldlt.solve(-g);
    if (!step.allFinite()) return fit;
    c += step.head<3>().cast<float>();
    r += static_cast<float>(step(3));
    if (step.norm() < 1e-5) break;
  }
  if ((c - start).norm() > max_shift || r < 0.5f * radius || r > 1.5f * radius) return fit;
  double ss = 0;
  int cap_points = 0;
  for (const Eigen::Vector3f& p : points) {
    bool cap = false;
    const float e = offset(p, c, &cap).norm() - r;
    ss += static_cast<double>(e) * e;
    cap_points += cap;
  }
  fit.centre = c;
  fit.rms = static_cast<float>(std::sqrt(ss / static_cast<double>(points.size())));
  fit.cap_points = cap_points;
  fit.radius = r;
  fit.ok = true;
  return fit;
}

ContactResult find_contacts(const std::vector<perception::Cluster>& bodies, const std::vector<perception::TrackedObject>& objects,
                            const perception::ModelDatabase& db, const ContactCamera& camera, const ContactConfig& cfg) {
  ContactResult out;
  std::vector<LiveObject> live;
  for (const auto& o : objects) {
    if (o.status == perception::TrackStatus::lost) continue;
    if (o.model < 0 || static_cast<size_t>(o.model) >= db.size())
      throw std::invalid_argument("find_contacts: object " + std::to_string(o.id) + " has model index " + std::to_string(o.model) +
                                  ", the database has " + std::to_string(db.size()));
    const perception::ObjectModel& m = db.model(static_cast<size_t>(o.model));
    Aabb b = m.bounds();
    b.min -= Eigen::Vector3f::Constant(cfg.area_distance);
    b.max += Eigen::Vector3f::Constant(cfg.area_distance);
    live.push_back({&o, &m, o.T_table_object.inverse(), b});
  }

  // Where a body point can matter at all: within area_distance + attach_distance of the table
  // (z) or of an object's box (table-frame bounds of the posed, grown box). A point farther than
  // that is neither a candidate nor within attach_distance of one (distances are 1-Lipschitz), so
  // most of an arm is dismissed by a few comparisons. The finger direction (step 6) still sees
  // every point.
  const float reach = cfg.area_distance + cfg.attach_distance;
  std::vector<Aabb> reach_boxes, finger_boxes;
  reach_boxes.reserve(live.size());
  finger_boxes.reserve(live.size());
  for (const LiveObject& lo : live) {
    Aabb t;
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3f q((corner & 1) ? lo.box.max.x() : lo.box.min.x(), (corner & 2) ? lo.box.max.y() : lo.box.min.y(),
                              (corner & 4) ? lo.box.max.z() : lo.box.min.z());
      t.extend(lo.track->T_table_object * q);
    }
    Aabb f = t;
    t.min -= Eigen::Vector3f::Constant(cfg.attach_distance);
    t.max += Eigen::Vector3f::Constant(cfg.attach_distance);
    reach_boxes.push_back(t);
    f.min -= Eigen::Vector3f::Constant(std::max(cfg.attach_distance, cfg.finger_length));
    f.max += Eigen::Vector3f::Constant(std::max(cfg.attach_distance, cfg.finger_length));
    finger_boxes.push_back(f);
  }
  const float finger_reach = cfg.area_distance + std::max(cfg.attach_distance, cfg.finger_length);

  // Work buffers kept between calls (per thread): a frame's bodies hold ~10⁴ points, and fresh
  // vectors of that size cost page faults every frame.
  thread_local std::vector<int> near;         // body point indices that can matter
  thread_local std::vector<PointClass> cls;   // per near point
  thread_local std::vector<int> parent;       // union-find over near points
  thread_local std::vector<Eigen::Vector3f> local_pts;
  thread_local std::vector<Eigen::Vector3f> finger_pts;  // body points step 6 may use
  thread_local std::vector<int> finger_near;             // per finger point: its index into near, -1 beyond reach
  for (size_t bi = 0; bi < bodies.size(); ++bi) {
    const size_t first = out.contacts.size();  // this body's contacts start here
    const std::vector<Eigen::Vector3f>& pts = bodies[bi].points_table;
    const int n = static_cast<int>(pts.size());
    out.stats.body_points += n;
    if (n == 0) continue;
    // 1. Classify every point that can matter against the table and the objects near it.
    near.clear();
    finger_pts.clear();
    finger_near.clear();
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3f& p = pts[static_cast<size_t>(i)];
      if (!p.allFinite()) continue;
      // Points within finger_length of a fingertip (which lies within area_distance of a
      // surface) are within finger_reach of one: those are all step 6 looks at.
      bool in_finger = p.z() < finger_reach;
      for (size_t k = 0; k < reach_boxes.size() && !in_finger; ++k) in_finger = in_box(finger_boxes[k], p);
      if (!in_finger) continue;
      finger_pts.push_back(p);
      bool in_reach = p.z() < reach;
      for (size_t k = 0; k < reach_boxes.size() && !in_reach; ++k) in_reach = in_box(reach_boxes[k], p);
      finger_near.push_back(in_reach ? static_cast<int>(near.size()) : -1);
      if (in_reach) near.push_back(i);
    }
    const int n_near = static_cast<int>(near.size());
    out.stats.near_points += n_near;
    cls.assign(static_cast<size_t>(n_near), PointClass{});
    std::vector<int> candidates, free_pts;  // indices into near
    int explained = 0;
    for (int li = 0; li < n_near; ++li) {
      const Eigen::Vector3f& p = pts[static_cast<size_t>(near[static_cast<size_t>(li)])];
      PointClass c;
      c.surface = -1;
      c.distance = p.z();
      c.table_distance = p.z();
      float sigma_p = -1;  // the depth noise at p, once a model box holds it
      for (size_t k = 0; k < live.size() && c.kind != PointClass::explained; ++k) {
        const Eigen::Vector3f q = live[k].T_object_table * p;
        if (!in_box(live[k].box, q)) continue;
        // The band of the object's own points: 3 σ of the depth noise on its surface there, σ(z)
        // over the cosine of the view's incidence on it (explain_by_incidence; at most
        // incidence_gain × σ(z), a surface seen obliquely), else incidence_gain × σ(z) everywhere.
        if (sigma_p < 0) sigma_p = cfg.sigma((p - camera.position_table).norm());
        const float explain_max = cfg.explain_sigmas * sigma_p * cfg.incidence_gain;
        const float explain_min = cfg.explain_by_incidence ? cfg.explain_sigmas * sigma_p : explain_max;
        // Quick accept: a sample nearer than min(4 mm, explain) bounds the distance model_distance
        // would give (point-to-plane at the nearest sample, which is nearer still), so the full
        // search is only needed for the points off the surface: an object's ~10³ own points cost a
        // lookup each instead of a walk.
        const int gs = live[k].model->grid_sample(q);
        if (gs >= 0 && (q - live[k].model->tracking().points[static_cast<size_t>(gs)]).squaredNorm() < std::pow(std::min(0.004f, explain_min), 2.0f)) {
          c.kind = PointClass::explained;
          continue;
        }
        int sample = -1;
        const float d = model_distance(*live[k].model, q, &sample);
        float explain = explain_max;
        if (cfg.explain_by_incidence && sample >= 0) {
          const Eigen::Vector3f v = live[k].T_object_table.linear() * (camera.position_table - p).normalized();
          const float cos_t = std::abs(v.dot(live[k].model->tracking().normals[static_cast<size_t>(sample)]));
          explain = cfg.explain_sigmas * sigma_p / std::max(cos_t, 1.0f / cfg.incidence_gain);
        }
        if (d < explain) {  // on the surface, or inside: the object's own point (or noise)
          c.kind = PointClass::explained;
          continue;
        }
        if (d < c.object_distance) c.object_distance = d, c.object = static_cast<int>(k);
        if (d < c.distance) {
          c.distance = d;
          c.surface = static_cast<int>(k);
        }
      }
      if (c.kind != PointClass::explained) c.kind = c.distance < cfg.area_distance ? PointClass::candidate : PointClass::free;
      cls[static_cast<size_t>(li)] = c;
      if (c.kind == PointClass::candidate) candidates.push_back(li);
      else if (c.kind == PointClass::free) free_pts.push_back(li);
      else ++explained;
    }
    out.stats.explained_points += explained;
    out.stats.candidate_points += static_cast<int>(candidates.size());
    if (candidates.empty()) continue;

    // 2. Touched areas: candidates within area_link of each other — of any surface: a finger on
    //    a side a few millimetres above the table has points nearer to either, and is one area.
    local_pts.clear();
    for (int i : near) local_pts.push_back(pts[static_cast<size_t>(i)]);
    parent.resize(static_cast<size_t>(n_near));
    std::iota(parent.begin(), parent.end(), 0);
    const Grid cand_grid(cfg.area_link, local_pts, candidates);
    for (int i : candidates)
      cand_grid.near(local_pts[static_cast<size_t>(i)], cfg.area_link, [&](int j) {
        if (!cfg.compete_along_finger && cls[static_cast<size_t>(j)].surface != cls[static_cast<size_t>(i)].surface) return;
        const int a = find_root(parent, i), b = find_root(parent, j);
        if (a != b) parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
      });
    std::unordered_map<int, std::vector<int>> areas;
    for (int i : candidates) areas[find_root(parent, i)].push_back(i);
    const Grid free_grid(cfg.attach_distance, local_pts, free_pts);
    // The hand's points for the finger's direction (steps 2b and 6): the object's own points of
    // step 1 left out (a touched object merges into the body; its points do not run along the finger).
    thread_local std::vector<Eigen::Vector3f> hand_pts;
    hand_pts.clear();
    for (size_t k = 0; k < finger_pts.size(); ++k) {
      const int li = finger_near[k];
      if (li < 0 || cls[static_cast<size_t>(li)].kind != PointClass::explained) hand_pts.push_back(finger_pts[k]);
    }
    // 2b. One fingertip, one surface: an area whose points are nearer to the table and to an
    //     object touches the one nearer along the finger's direction from the fingertip's rough
    //     centre (its lowest points' centroid moved back r/2 along the view); without a measured
    //     direction, the one of the smaller clearance.
    auto area_surface = [&](const std::vector<int>& area) {
      std::unordered_map<int, int> votes;
      for (int i : area) ++votes[cls[static_cast<size_t>(i)].surface];
      int obj = -1, best = 0;
      for (const auto& [sf, nv] : votes)
        if (sf >= 0 && nv > best) best = nv, obj = sf;
      if (obj < 0) return -1;
      if (!votes.count(-1)) return obj;
      auto clearance_to = [&](int sf) {
        std::vector<float> d;
        for (int i : area) d.push_back(cls[static_cast<size_t>(i)].to(sf));
        const size_t rank = std::min(static_cast<size_t>(std::max(cfg.clearance_rank, 0)), d.size() - 1);
        std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(rank), d.end());
        return d[rank];
      };
      float lowest = std::numeric_limits<float>::infinity();
      for (int i : area) lowest = std::min(lowest, cls[static_cast<size_t>(i)].distance);
      Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
      int nt = 0;
      for (int i : area)
        if (cls[static_cast<size_t>(i)].distance <= lowest + cfg.fingertip_radius) centroid += local_pts[static_cast<size_t>(i)], ++nt;
      centroid /= static_cast<float>(std::max(nt, 1));
      const FingerAxis fa = finger_axis(hand_pts, centroid, cfg);
      if (!fa.ok) return clearance_to(obj) <= clearance_to(-1) ? obj : -1;
      const Eigen::Vector3f centre = centroid - 0.5f * cfg.fingertip_radius * (camera.position_table - centroid).normalized();
      const float s_table = table_along(centre, fa.dir);
      return object_along(live[static_cast<size_t>(obj)], centre, fa.dir, s_table) < s_table ? obj : -1;
    };

    for (auto& [root, area_all] : areas) {
      ++out.stats.areas;
      const int surface = cfg.compete_along_finger ? area_surface(area_all) : cls[static_cast<size_t>(area_all.front())].surface;
      // 3. Its points near that surface, their lowest ones and the fingertip's cap above them.
      std::vector<int> area;
      std::vector<float> ds;
      for (int i : area_all) {
        const float d = cls[static_cast<size_t>(i)].to(surface);
        if (d < cfg.area_distance) area.push_back(i), ds.push_back(d);
      }
      if (area.empty()) continue;
      std::vector<float> sorted = ds;
      const size_t rank = std::min(static_cast<size_t>(std::max(cfg.clearance_rank, 0)), sorted.size() - 1);
      std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(rank), sorted.end());
      const float clearance = sorted[rank];
      std::vector<int> tip;
      Eigen::Vector3f tip_centroid = Eigen::Vector3f::Zero();
      for (size_t a = 0; a < area.size(); ++a)
        if (ds[a] <= clearance + cfg.fingertip_radius) {
          tip.push_back(area[a]);
          tip_centroid += local_pts[static_cast<size_t>(area[a])];
        }
      tip_centroid /= static_cast<float>(tip.size());
      const float range = (tip_centroid - camera.position_table).norm();
      // 6 (measured here, used by step 3). The finger's direction: principal axis of the hand
      // near the tip, pointing at the tip.
      const FingerAxis fa = finger_axis(hand_pts, tip_centroid, cfg);
      // Too small on the finger (seen along its axis, a finger's tip covers few pixels), too
      // large face-on (a palm or a group of knuckles: flat, seen face-on).
      const float tip_area = footprint_area(local_pts, tip, fa, camera, cfg);
      if (tip_area < cfg.min_tip_area) {
        ++out.stats.rejected_small;
        continue;
      }
      if (footprint_area(local_pts, tip, FingerAxis{}, camera, cfg) > cfg.max_tip_area) {
        ++out.stats.rejected_large;
        continue;
      }
      // ... and fingertip-sized in extent: two fingers' areas joined by a few points between them
      // (flying pixels under a palm) have a fingertip's area, not its extent.
      float extent2 = 0;
      for (int i : tip) extent2 = std::max(extent2, (local_pts[static_cast<size_t>(i)] - tip_centroid).squaredNorm());
      if (extent2 > cfg.max_tip_extent * cfg.max_tip_extent) {
        ++out.stats.rejected_large;
        continue;
      }
      // 4. Attached to the rest of the body?
      bool attached = false;
      for (int i : area_all) {
        free_grid.near(local_pts[static_cast<size_t>(i)], cfg.attach_distance, [&](int) { attached = true; });
        if (attached) break;
      }
      if (!attached) {
        ++out.stats.rejected_detached;
        continue;
      }
      // 5. The touch point: the surface point closest to the fingertip's centre.
      // The hand's points near the tip (the object's own points set aside): the finger's direction
      // from their principal axis, then the capsule end fitted to them (fit_fingertip).
      auto fit_capsule = [&](const ContactConfig& cf, const Eigen::Vector3f& centroid, const Eigen::Vector3f& start, float sigma,
                             FingertipFit* fit) {
        thread_local std::vector<Eigen::Vector3f> hand, fit_pts;
        hand.clear();
        fit_pts.clear();
        const float fl2 = cf.finger_length * cf.finger_length, fr2 = cf.capsule_points_radius * cf.capsule_points_radius;
        for (int li = 0; li < n_near; ++li) {
          if (cls[static_cast<size_t>(li)].kind == PointClass::explained) continue;
          const Eigen::Vector3f& p = local_pts[static_cast<size_t>(li)];
          const float d2 = (p - centroid).squaredNorm();
          if (d2 <= fl2) hand.push_back(p);
          if (d2 <= fr2) fit_pts.push_back(p);
        }
        if (hand.size() < 10) return false;
        Eigen::Vector3f mean = Eigen::Vector3f::Zero();
        for (const auto& p : hand) mean += p;
        mean /= static_cast<float>(hand.size());
        Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
        for (const auto& p : hand) cov += (p - mean) * (p - mean).transpose();
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> es(cov);
        const float l1 = std::max(es.eigenvalues()(2), 0.0f), l2 = std::max(es.eigenvalues()(1), 1e-12f);
        if (std::sqrt(l1 / l2) < cf.min_finger_elongation) return false;
        Eigen::Vector3f dir = es.eigenvectors().col(2);
        if (dir.dot(centroid - mean) < 0) dir = -dir;
        *fit = fit_fingertip(fit_pts, start, dir, cf.capsule_radius > 0 ? cf.capsule_radius : cf.fingertip_radius, cf.capsule_iterations, sigma, cf.capsule_max_shift,
                             cf.capsule_fit_radius);
        return fit->ok;
      };
      TouchContact c;
      c.body = static_cast<int>(bi);
      c.clearance = clearance;
      c.range = range;
      c.sigma = cfg.sigma(range) * cfg.incidence_gain;
      c.area_points = static_cast<int>(area.size());
      c.tip_points = static_cast<int>(tip.size());
      c.tip_area = tip_area;
      const Eigen::Vector3f to_camera = (camera.position_table - tip_centroid).normalized();
      c.fingertip_table = tip_centroid - 0.5f * cfg.fingertip_radius * to_camera;
      if (surface < 0) {
        c.surface = SurfaceKind::table;
        c.point_table = Eigen::Vector3f(c.fingertip_table.x(), c.fingertip_table.y(), 0.0f);
        c.point_object = c.point_table;
        c.normal_table = Eigen::Vector3f::UnitZ();
        c.tip_height = c.fingertip_table.z();
      } else {
        const LiveObject& lo = live[static_cast<size_t>(surface)];
        c.surface = SurfaceKind::object;
        c.object_id = lo.track->id;
        c.model = lo.track->model;
        c.model_name = lo.track->model_name;
        Eigen::Vector3f f_obj = lo.T_object_table * c.fingertip_table;
        perception::NearestResult nr = lo.model->nearest(f_obj);
        // A side seen edge-on: the camera sees the finger's top and none of its underside, so the
        // area's closest points (within σ of its clearance) are the top of the fingertip.
        const Eigen::Vector3f n_table = lo.track->T_table_object.linear() * lo.model->tracking().normals[static_cast<size_t>(nr.index)];
        if (std::abs(n_table.dot(to_camera)) < cfg.side_view_cos) {
          Eigen::Vector3f m = Eigen::Vector3f::Zero();
          int k = 0;
          for (size_t a = 0; a < area.size(); ++a)
            if (ds[a] <= clearance + c.sigma) m += local_pts[static_cast<size_t>(area[a])], ++k;
          // Those are the finger's top: its centre lies a radius below them, away from the camera.
          c.fingertip_table = m / static_cast<float>(std::max(k, 1)) - cfg.fingertip_radius * to_camera;
          f_obj = lo.T_object_table * c.fingertip_table;
          nr = lo.model->nearest(f_obj);
        } else if (FingertipFit fit; cfg.capsule_fit && fit_capsule(cfg, tip_centroid, c.fingertip_table, c.sigma, &fit)) {
          // A top, the fingertip's centre fitted: the surface point nearest to that sphere is where
          // it rests — on a valley's wall too, where the point under the centre is not.
          c.fingertip_table = fit.centre;
          f_obj = lo.T_object_table * c.fingertip_table;
          nr = lo.model->nearest(f_obj);
          if (cfg.capsule_normal_foot) {
            const int kn = sample_normal_through(*lo.model, f_obj);
            if (kn >= 0) nr.index = kn;
          }
          const Eigen::Vector3f v_obj = lo.T_object_table.linear() * to_camera;
          const int k = sample_under(*lo.model, f_obj, v_obj);
          if (k >= 0) {
            c.curvature = mean_curvature(*lo.model, k, cfg.fingertip_radius);
            if (cfg.concave_under && c.curvature * cfg.fingertip_radius < -cfg.concave_curvature) nr.index = k;
          }
        } else if (cfg.concave_under) {
          // In a spot more concave than the fingertip (curvature radius below its radius: a
          // valley it cannot reach the bottom of), the surface point nearest to its centre lies on
          // a wall, and the walls' normals cross above the bottom, so that a millimetre of error
          // in the centre moves the nearest point by several (§9.2's ambiguity). There the touch
          // point is the surface under the fingertip's centre along the view: the centre's
          // position across the view is measured well, its depth is not.
          const Eigen::Vector3f v_obj = lo.T_object_table.linear() * to_camera;
          const int k = sample_under(*lo.model, f_obj, v_obj);
          if (k >= 0) {
            c.curvature = mean_curvature(*lo.model, k, cfg.fingertip_radius);
            if (c.curvature * cfg.fingertip_radius < -cfg.concave_curvature) nr.index = k;
          }
        }
        const Eigen::Vector3f& q = lo.model->tracking().points[static_cast<size_t>(nr.index)];
        const Eigen::Vector3f& nq = lo.model->tracking().normals[static_cast<size_t>(nr.index)];
        // Onto the sample's tangent plane, but no farther from the sample than the cloud's spacing.
        Eigen::Vector3f p_obj = f_obj - (f_obj - q).dot(nq) * nq;
        if ((p_obj - q).norm() > 0.002f) p_obj = q + (p_obj - q).normalized() * 0.002f;
        c.tip_height = (f_obj - q).dot(nq);
        c.sample = nr.index;
        c.triangle = lo.model->tracking().triangles.empty() ? -1 : lo.model->tracking().triangles[static_cast<size_t>(nr.index)];
        c.point_object = p_obj;
        c.point_table = lo.track->T_table_object * p_obj;
        c.normal_table = lo.track->T_table_object.linear() * nq;
      }
      // 6. The finger's direction (measured before step 3).
      if (fa.ok) {
        c.has_finger = true;
        c.finger_dir = fa.dir;
        c.finger_tip = fa.tip;
        c.finger_base = fa.tip - cfg.finger_length * fa.dir;
      }
      out.contacts.push_back(c);
    }
    const Eigen::Vector3f centroid = body_centroid(pts);
    // 9 (before 7, so that a knuckle's contact competes with nothing). Only where the body ends:
    //    a curled finger, a palm or an arm over a surface has the rest of the hand ahead of it.
    if (cfg.end_beyond > 0 && out.contacts.size() > first) {
      thread_local std::vector<char> skip;
      skip.assign(pts.size(), 0);
      for (int li = 0; li < n_near; ++li) {
        const PointClass& pc = cls[static_cast<size_t>(li)];
        if (pc.kind == PointClass::explained || pc.object_distance < cfg.end_object_band) skip[static_cast<size_t>(near[static_cast<size_t>(li)])] = 1;
      }
      keep_body_ends(pts, skip, centroid, live, first, cfg, out);
    }
    // 7. One fingertip, one surface: where the table and an object compete for the same finger
    //    (a finger on a side a few millimetres above the table has points nearer to either),
    //    the surface nearer along the finger's direction wins.
    if (cfg.compete_along_finger && out.contacts.size() > first) compete_along_finger(live, first, cfg, out);
    // 8. A table contact of this body behind one of its object contacts — nearer the arm (the
    //    body's centroid), within sibling_distance — is a curled finger under a hand whose index
    //    finger touches a low side, not a touch of its own: only a finger's end touches.
    if (cfg.sibling_distance > 0 && out.contacts.size() > first + 1) {
      std::vector<TouchContact> kept;
      for (size_t a = first; a < out.contacts.size(); ++a) {
        const TouchContact& t = out.contacts[a];
        bool sibling = false;
        if (t.body == static_cast<int>(bi) && t.surface == SurfaceKind::table)
          for (size_t b = first; b < out.contacts.size() && !sibling; ++b) {
            const TouchContact& o = out.contacts[b];
            const Eigen::Vector3f out_dir = (o.fingertip_table - centroid).normalized();
            sibling = o.body == t.body && o.surface == SurfaceKind::object && o.clearance <= t.clearance + cfg.fingertip_radius &&
                      (o.fingertip_table - t.fingertip_table).norm() <= cfg.sibling_distance &&
                      (o.fingertip_table - t.fingertip_table).dot(out_dir) > 0;
          }
        if (sibling) ++out.stats.rejected_sibling;
        else kept.push_back(t);
      }
      out.contacts.erase(out.contacts.begin() + static_cast<std::ptrdiff_t>(first), out.contacts.end());
      out.contacts.insert(out.contacts.end(), kept.begin(), kept.end());
    }
  }
  return out;
}

}  // namespace flowput::touch
