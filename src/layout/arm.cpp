#include "layout/arm.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace flowput::layout {

namespace {

constexpr size_t kMaxVerts = 64;

double cross2(const Eigen::Vector2f& a, const Eigen::Vector2f& b) {
  return static_cast<double>(a.x()) * b.y() - static_cast<double>(a.y()) * b.x();
}

// Sutherland–Hodgman: the convex polygon `subject` (n vertices in `buf`) clipped by the convex
// counter-clockwise polygon `clip`; returns the vertex count, the result in `buf`.
size_t clip_convex(std::array<Eigen::Vector2f, kMaxVerts>& buf, size_t n, const Eigen::Vector2f* clip, size_t m) {
  std::array<Eigen::Vector2f, kMaxVerts> out;
  for (size_t k = 0; k < m && n > 0; ++k) {
    const Eigen::Vector2f e0 = clip[k], d = clip[(k + 1) % m] - e0;
    size_t w = 0;
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector2f& p = buf[i];
      const Eigen::Vector2f& q = buf[(i + 1) % n];
      const double sp = cross2(d, p - e0), sq = cross2(d, q - e0);
      if (sp >= 0 && w < kMaxVerts) out[w++] = p;
      if ((sp >= 0) != (sq >= 0) && w < kMaxVerts) out[w++] = p + (q - p) * static_cast<float>(sp / (sp - sq));
    }
    std::copy(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(w), buf.begin());
    n = w;
  }
  return n;
}

double polygon_area(const std::array<Eigen::Vector2f, kMaxVerts>& p, size_t n) {
  double a = 0;
  for (size_t i = 0; i < n; ++i) a += cross2(p[i], p[(i + 1) % n]);
  return std::max(0.0, 0.5 * a);
}

double clipped_area(const Eigen::Vector2f* subject, size_t n, const Eigen::Vector2f* clip, size_t m) {
  if (n < 3 || n > kMaxVerts) return 0;
  std::array<Eigen::Vector2f, kMaxVerts> buf;
  std::copy(subject, subject + n, buf.begin());
  return polygon_area(buf, clip_convex(buf, n, clip, m));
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

// Vertices of the unit-area-preserving regular k-gon of a unit circle: circumradius R with
// (k/2) R² sin(2π/k) = π.
const std::vector<Eigen::Vector2f>& unit_disc(int k) {
  static thread_local std::vector<std::vector<Eigen::Vector2f>> cache(ArmShape::kMaxSides + 1);
  std::vector<Eigen::Vector2f>& d = cache[static_cast<size_t>(k)];
  if (d.empty()) {
    const double R = std::sqrt(2 * std::numbers::pi / (k * std::sin(2 * std::numbers::pi / k)));
    for (int i = 0; i < k; ++i) {
      const double t = 2 * std::numbers::pi * i / k;
      d.emplace_back(static_cast<float>(R * std::cos(t)), static_cast<float>(R * std::sin(t)));
    }
  }
  return d;
}

}  // namespace

double convex_overlap_area(const std::vector<Eigen::Vector2f>& a, const std::vector<Eigen::Vector2f>& b) {
  return clipped_area(a.data(), a.size(), b.data(), b.size());
}

Eigen::Vector2f touch_point(const Element& e, const ElementPose& v) {
  const Eigen::Vector2f u(std::cos(v.alpha), std::sin(v.alpha)), w(-u.y(), u.x());
  return v.centre() + v.s * (e.touch.x() * u + e.touch.y() * w);
}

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
  s.hand_centre = touch + cfg.hand_offset * a + side * cfg.hand_lateral * n;
  s.hand_radius = cfg.hand_radius;
  Eigen::Vector2f f = shoulder - s.hand_centre;
  if (f.squaredNorm() < 1e-12f) f = a;
  f.normalize();
  s.forearm = {s.hand_centre + 0.5f * cfg.forearm_length * f, 0.5f * cfg.forearm_length, 0.5f * cfg.forearm_width,
               std::atan2(f.y(), f.x())};
  // The disc as a regular polygon of the same area.
  const int k = std::clamp(cfg.circle_sides, 8, ArmShape::kMaxSides);
  const std::vector<Eigen::Vector2f>& unit = unit_disc(k);
  s.disc_n = k;
  for (int i = 0; i < k; ++i) s.disc[static_cast<size_t>(i)] = s.hand_centre + cfg.hand_radius * unit[static_cast<size_t>(i)];
  const auto fc = s.forearm.corners();
  std::array<Eigen::Vector2f, kMaxVerts> buf;
  std::copy(s.disc.begin(), s.disc.begin() + k, buf.begin());
  const size_t m = std::min(clip_convex(buf, static_cast<size_t>(k), fc.data(), 4), s.disc_and_forearm.size());
  std::copy(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(m), s.disc_and_forearm.begin());
  s.both_n = static_cast<int>(m);
  Eigen::Vector2f lo, hi;
  bounds(s.disc.data(), static_cast<size_t>(k), s.lo, s.hi);
  bounds(fc.data(), 4, lo, hi);
  s.lo = s.lo.cwiseMin(lo);
  s.hi = s.hi.cwiseMax(hi);
  return s;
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

double ArmShape::cover_area(const RotatedRect& r) const {
  const auto rc = r.corners();
  Eigen::Vector2f rlo = rc[0], rhi = rc[0];
  for (const auto& p : rc) {
    rlo = rlo.cwiseMin(p);
    rhi = rhi.cwiseMax(p);
  }
  if (boxes_apart(lo, hi, rlo, rhi)) return 0;
  double a = 0;
  const Eigen::Vector2f dr(hand_radius, hand_radius);
  const bool near_disc = !boxes_apart(hand_centre - 1.1f * dr, hand_centre + 1.1f * dr, rlo, rhi);
  if (near_disc)
    a += clipped_area(disc.data(), static_cast<size_t>(disc_n), rc.data(), 4) -
         clipped_area(disc_and_forearm.data(), static_cast<size_t>(both_n), rc.data(), 4);
  if (rects_intersect(forearm, r)) a += overlap_area(forearm, r);
  return std::max(0.0, a);
}

}  // namespace flowput::layout
