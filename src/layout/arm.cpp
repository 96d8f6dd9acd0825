#include "layout/arm.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>

namespace flowput::layout {

namespace {

constexpr size_t kMaxVerts = 64;

double cross2(const Eigen::Vector2f& a, const Eigen::Vector2f& b) {
  return static_cast<double>(a.x()) * b.y() - static_cast<double>(a.y()) * b.x();
}

// Sutherland–Hodgman: the convex polygon `subject` (n vertices in `buf`) clipped by the convex
// counter-clockwise polygon `clip`; returns the vertex count, the result in `buf`. Each vertex's
// side of an edge is computed once (it serves as the start and the end of two segments), the two
// buffers alternate instead of being copied back, and an edge with every vertex inside leaves the
// polygon as it is (what the general step would output, vertex for vertex). `radius` > 0: every
// vertex of the subject lies within it of `centre`, so an edge whose line is farther than that
// (by a margin far above rounding) has every vertex inside without testing each.
size_t clip_convex(std::array<Eigen::Vector2f, kMaxVerts>& buf, size_t n, const Eigen::Vector2f* clip, size_t m, float radius = -1,
                   const Eigen::Vector2f& centre = Eigen::Vector2f::Zero()) {
  const double r_margin = 1.0001 * static_cast<double>(radius) + 1e-7;
  std::array<Eigen::Vector2f, kMaxVerts> other;
  std::array<double, kMaxVerts> side;
  Eigen::Vector2f* in = buf.data();
  Eigen::Vector2f* out = other.data();
  for (size_t k = 0; k < m && n > 0; ++k) {
    const Eigen::Vector2f e0 = clip[k], d = clip[k + 1 < m ? k + 1 : 0] - e0;
    if (radius > 0) {  // the centre's signed distance to the edge's line, times |d|
      const double c = cross2(d, centre - e0);
      if (c > 0 && c * c >= r_margin * r_margin * static_cast<double>(d.squaredNorm())) continue;
    }
    bool all_in = true;
    for (size_t i = 0; i < n; ++i) {
      side[i] = cross2(d, in[i] - e0);
      all_in = all_in && side[i] >= 0;
    }
    if (all_in) continue;
    size_t w = 0;
    for (size_t i = 0; i < n; ++i) {
      const size_t j = i + 1 < n ? i + 1 : 0;
      const Eigen::Vector2f& p = in[i];
      const Eigen::Vector2f& q = in[j];
      const double sp = side[i], sq = side[j];
      if (sp >= 0 && w < kMaxVerts) out[w++] = p;
      if ((sp >= 0) != (sq >= 0) && w < kMaxVerts) out[w++] = p + (q - p) * static_cast<float>(sp / (sp - sq));
    }
    std::swap(in, out);
    n = w;
  }
  if (in != buf.data()) std::copy(in, in + n, buf.begin());
  return n;
}

double polygon_area(const std::array<Eigen::Vector2f, kMaxVerts>& p, size_t n) {
  double a = 0;
  for (size_t i = 0; i < n; ++i) a += cross2(p[i], p[i + 1 < n ? i + 1 : 0]);
  return std::max(0.0, 0.5 * a);
}

double clipped_area(const Eigen::Vector2f* subject, size_t n, const Eigen::Vector2f* clip, size_t m, float radius = -1,
                    const Eigen::Vector2f& centre = Eigen::Vector2f::Zero()) {
  if (n < 3 || n > kMaxVerts) return 0;
  std::array<Eigen::Vector2f, kMaxVerts> buf;
  std::copy(subject, subject + n, buf.begin());
  return polygon_area(buf, clip_convex(buf, n, clip, m, radius, centre));
}

bool boxes_apart(const Eigen::Vector2f& alo, const Eigen::Vector2f& ahi, const Eigen::Vector2f& blo, const Eigen::Vector2f& bhi) {
  return alo.x() > bhi.x() || blo.x() > ahi.x() || alo.y() > bhi.y() || blo.y() > ahi.y();
}

void bounds(const Eigen::Vector2f* pts, size_t n, Eigen::Vector2f& lo, Eigen::Vector2f& hi) {
  lo = hi = pts[0];
  for (size_t i = 0; i < n; ++i) {
    lo = lo.cwiseMin(pts[i]);
    hi = hi.cwiseMax(pts[i]);
  }
}

}  // namespace

double convex_overlap_area(const std::vector<Eigen::Vector2f>& a, const std::vector<Eigen::Vector2f>& b) {
  return clipped_area(a.data(), a.size(), b.data(), b.size());
}

Eigen::Vector2f touch_point(const Element& e, const ElementPose& v) {
  const Eigen::Vector2f u(std::cos(v.alpha), std::sin(v.alpha)), w(-u.y(), u.x());
  return v.centre() + v.s * (e.touch.x() * u + e.touch.y() * w);
}

struct ArmShape::Local {
  float hand_radius = 0, half_h = 0, length = 0;
  int sides = 0;
  std::array<Eigen::Vector2f, kMaxVerts> disc{};  // the equal-area polygon
  size_t disc_n = 0;
  std::array<Eigen::Vector2f, kMaxVerts> both{};  // disc ∩ the forearm [0, length] × [−half_h, half_h]
  size_t both_n = 0;
};

namespace {

// The arm's polygons in its own frame, for the last few configurations (thread-local, immutable once made).
// The forearm is at least as long as the disc's radius, so their intersection does not depend on
// its length: the local forearm is taken far longer than any.
const ArmShape::Local* local_shape(float radius, float half_h, int sides) {
  static thread_local std::vector<std::unique_ptr<ArmShape::Local>> made;
  const int k = std::clamp(sides, 8, 32);
  for (const auto& l : made)
    if (l->hand_radius == radius && l->half_h == half_h && l->sides == k) return l.get();
  auto l = std::make_unique<ArmShape::Local>();
  l->hand_radius = radius, l->half_h = half_h, l->length = 100.0f, l->sides = k;
  // Circumradius R with (k/2) R² sin(2π/k) = π r²: the polygon has the disc's area.
  const double R = radius * std::sqrt(2 * std::numbers::pi / (k * std::sin(2 * std::numbers::pi / k)));
  for (int i = 0; i < k; ++i) {
    const double t = 2 * std::numbers::pi * (i + 0.5) / k;
    l->disc[static_cast<size_t>(i)] = Eigen::Vector2f(static_cast<float>(R * std::cos(t)), static_cast<float>(R * std::sin(t)));
  }
  l->disc_n = static_cast<size_t>(k);
  const Eigen::Vector2f fore[4] = {{0, -l->half_h}, {l->length, -l->half_h}, {l->length, l->half_h}, {0, l->half_h}};
  l->both = l->disc;
  l->both_n = clip_convex(l->both, l->disc_n, fore, 4);
  if (made.size() >= 8) made.erase(made.begin());
  made.push_back(std::move(l));
  return made.back().get();
}

}  // namespace

ArmShape arm_shape(const Eigen::Vector2f& touch, const Eigen::Vector3f& eye, Hand hand, const ArmConfig& cfg) {
  ArmShape s;
  s.touch = touch;
  const float side = hand == Hand::right ? 1.0f : -1.0f;
  Eigen::Vector2f look = touch - eye.head<2>();
  if (look.squaredNorm() < 1e-12f) look = Eigen::Vector2f(0, 1);
  look.normalize();
  const Eigen::Vector2f right(look.y(), -look.x());  // the viewer's right, looking at the touch point
  const Eigen::Vector2f shoulder = eye.head<2>() + side * cfg.shoulder_offset * right;
  Eigen::Vector2f a = shoulder - touch;  // from the touch point towards the shoulder
  if (a.squaredNorm() < 1e-12f) a = -look;
  a.normalize();
  const Eigen::Vector2f n(-a.y(), a.x());  // the right hand's outer side (its right, the arm pointing away from the user)
  // The footprint: the disc's centre (the wrist) and the elbow.
  const Eigen::Vector2f wrist = touch + cfg.hand_offset * a + side * cfg.hand_lateral * n;
  Eigen::Vector2f f0 = shoulder - wrist;
  if (f0.squaredNorm() < 1e-12f) f0 = a;
  f0.normalize();
  const Eigen::Vector2f elbow = wrist + cfg.forearm_length * f0;
  // As the eye sees them: a point at height z above p lies on the table at p + (p − e) z / (H − z),
  // a disc at height z is scaled by H / (H − z). Heights are capped below the eye.
  const Eigen::Vector2f e = eye.head<2>();
  const float H = eye.z();
  auto lift = [&](float z) { return std::clamp(z, 0.0f, 0.8f * H); };
  const float zh = lift(cfg.hand_height), ze = lift(cfg.elbow_height);
  auto seen = [&](const Eigen::Vector2f& p, float z) { return Eigen::Vector2f(p + (p - e) * (z / (H - z))); };
  s.hand_centre = seen(wrist, zh);
  s.hand_radius = cfg.hand_radius * H / (H - zh);
  const Eigen::Vector2f elbow_seen = seen(elbow, ze);
  Eigen::Vector2f f = elbow_seen - s.hand_centre;
  const float length = std::max(f.norm(), s.hand_radius);
  f = f.squaredNorm() > 1e-12f ? Eigen::Vector2f(f.normalized()) : f0;
  s.cos_f = f.x(), s.sin_f = f.y();
  const float half_h = std::min(0.5f * cfg.forearm_width * H / (H - 0.5f * (zh + ze)), s.hand_radius);
  s.forearm = {s.hand_centre + 0.5f * length * f, 0.5f * length, half_h, std::atan2(f.y(), f.x())};
  s.local = local_shape(s.hand_radius, half_h, cfg.circle_sides);
  const Eigen::Vector2f fv(-f.y(), f.x());
  const Eigen::Vector2f& fcen = s.forearm.centre;
  s.forearm_corners = {fcen - s.forearm.half_w * f - half_h * fv, fcen + s.forearm.half_w * f - half_h * fv,
                       fcen + s.forearm.half_w * f + half_h * fv, fcen - s.forearm.half_w * f + half_h * fv};
  const auto& fc = s.forearm_corners;
  bounds(fc.data(), 4, s.lo, s.hi);
  const float R = s.local->disc[0].norm();
  s.lo = s.lo.cwiseMin(s.hand_centre - Eigen::Vector2f(R, R));
  s.hi = s.hi.cwiseMax(s.hand_centre + Eigen::Vector2f(R, R));
  return s;
}

std::vector<Eigen::Vector2f> ArmShape::disc_polygon() const {
  std::vector<Eigen::Vector2f> out;
  for (size_t i = 0; i < local->disc_n; ++i) {
    const Eigen::Vector2f& q = local->disc[i];
    out.push_back(hand_centre + Eigen::Vector2f(cos_f * q.x() - sin_f * q.y(), sin_f * q.x() + cos_f * q.y()));
  }
  return out;
}

bool ArmShape::contains(const Eigen::Vector2f& p) const {
  if ((p - hand_centre).squaredNorm() <= hand_radius * hand_radius) return true;
  const Eigen::Vector2f u(std::cos(forearm.alpha), std::sin(forearm.alpha)), v(-u.y(), u.x());
  const Eigen::Vector2f d = p - forearm.centre;
  return std::abs(d.dot(u)) <= forearm.half_w && std::abs(d.dot(v)) <= forearm.half_h;
}

double ArmShape::area() const {
  // Disc + rectangle − their intersection. The rectangle starts at the disc's centre and is at
  // least as long as the radius, so the intersection is the band |y| ≤ h of the half disc ahead:
  // ∫_{−h}^{h} √(r² − y²) dy = h √(r² − h²) + r² asin(h / r) (h = half width, capped at r).
  const double r = hand_radius, h = std::min<double>(forearm.half_h, r);
  const double lens = h * std::sqrt(std::max(0.0, r * r - h * h)) + r * r * std::asin(h / r);
  return std::numbers::pi * r * r + 4.0 * forearm.half_w * forearm.half_h - lens;
}

RectGeometry::RectGeometry(const RotatedRect& rect) : r(rect) {
  u = Eigen::Vector2f(std::cos(r.alpha), std::sin(r.alpha));
  v = Eigen::Vector2f(-u.y(), u.x());
  corners = {r.centre - r.half_w * u - r.half_h * v, r.centre + r.half_w * u - r.half_h * v, r.centre + r.half_w * u + r.half_h * v,
             r.centre - r.half_w * u + r.half_h * v};
  const Eigen::Vector2f ext(r.half_w * std::abs(u.x()) + r.half_h * std::abs(v.x()), r.half_w * std::abs(u.y()) + r.half_h * std::abs(v.y()));
  lo = r.centre - ext;
  hi = r.centre + ext;
}

double ArmShape::cover_area(const RectGeometry& g) const {
  if (boxes_apart(lo, hi, g.lo, g.hi)) return 0;
  // Does the rectangle meet the forearm (separating axes, both rectangles' axes known)?
  const Eigen::Vector2f fu(cos_f, sin_f), fv(-sin_f, cos_f), dc = g.r.centre - forearm.centre;
  auto separated = [&](const Eigen::Vector2f& axis) {
    const float ea = forearm.half_w * std::abs(fu.dot(axis)) + forearm.half_h * std::abs(fv.dot(axis));
    const float eb = g.r.half_w * std::abs(g.u.dot(axis)) + g.r.half_h * std::abs(g.v.dot(axis));
    return std::abs(dc.dot(axis)) >= ea + eb;
  };
  const bool meets_forearm = !(separated(fu) || separated(fv) || separated(g.u) || separated(g.v));
  // The rectangle's corners lie within its half diagonal of its centre.
  const float half_diag = std::sqrt(g.r.half_w * g.r.half_w + g.r.half_h * g.r.half_h);
  double a = meets_forearm ? clipped_area(g.corners.data(), 4, forearm_corners.data(), 4, half_diag, g.r.centre) : 0.0;
  // The disc: the rectangle into the arm's frame, the frame's polygons clipped by it (only when
  // the rectangle comes within the polygon's circumradius of the hand's centre; the disc's part
  // inside the forearm only when it meets the forearm).
  const float R = local->disc[0].norm();
  const Eigen::Vector2f d = g.r.centre - hand_centre;
  const float ex = std::max(0.0f, std::abs(d.dot(g.u)) - g.r.half_w), ey = std::max(0.0f, std::abs(d.dot(g.v)) - g.r.half_h);
  if (ex * ex + ey * ey < R * R) {
    std::array<Eigen::Vector2f, 4> q;
    for (size_t i = 0; i < 4; ++i) {
      const Eigen::Vector2f p = g.corners[i] - hand_centre;
      q[i] = Eigen::Vector2f(cos_f * p.x() + sin_f * p.y(), -sin_f * p.x() + cos_f * p.y());
    }
    // Both polygons lie within R of the hand's centre (the frame's origin).
    a += clipped_area(local->disc.data(), local->disc_n, q.data(), 4, R);
    if (meets_forearm) a -= clipped_area(local->both.data(), local->both_n, q.data(), 4, R);
  }
  return std::max(0.0, a);
}

}  // namespace flowput::layout
