// Step 3 of find_contacts (docs/TOUCH.md): the tip's area measured on the finger. Constructed
// input whose geometry is known exactly: a capsule finger (a sphere on a shaft of the same radius)
// resting on the table, ray-cast from the contact search's camera one ray per pixel (366 px focal
// length, looking straight down), at steep angles with the view running along the finger, and at
// shallow ones seen broadside.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "touch/touch_contacts.hpp"

namespace flowput::touch {
namespace {

constexpr float kDeg = 3.14159265f / 180.0f;

// The first point along the ray o + t·d (d unit) on the capsule of `radius` around the segment
// a–b, or NaN when the ray misses it or meets the table (z = 0) first.
Eigen::Vector3f cast(const Eigen::Vector3f& o, const Eigen::Vector3f& d, const Eigen::Vector3f& a, const Eigen::Vector3f& b, float radius) {
  float best = std::numeric_limits<float>::infinity();
  auto sphere = [&](const Eigen::Vector3f& c) {
    const Eigen::Vector3f w = o - c;
    const float bq = w.dot(d), cq = w.squaredNorm() - radius * radius, disc = bq * bq - cq;
    if (disc >= 0 && -bq - std::sqrt(disc) > 0) best = std::min(best, -bq - std::sqrt(disc));
  };
  sphere(a), sphere(b);
  const Eigen::Vector3f ab = (b - a).normalized();
  const float len = (b - a).norm();
  const Eigen::Vector3f w = o - a;
  const Eigen::Vector3f dp = d - d.dot(ab) * ab, wp = w - w.dot(ab) * ab;
  const float qa = dp.squaredNorm(), qb = 2 * dp.dot(wp), qc = wp.squaredNorm() - radius * radius, disc = qb * qb - 4 * qa * qc;
  if (qa > 1e-12f && disc >= 0) {
    const float t = (-qb - std::sqrt(disc)) / (2 * qa);
    const float s = (w + t * d).dot(ab);
    if (t > 0 && s >= 0 && s <= len) best = std::min(best, t);
  }
  const float t_table = d.z() < 0 ? -o.z() / d.z() : std::numeric_limits<float>::infinity();
  if (!(best < t_table)) return Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
  return o + best * d;
}

// A finger of `radius` touching the table at `contact`, coming in `down_deg` below the horizontal
// along the unit heading h (table plane), its shaft 12 cm long; every pixel's point on it.
perception::Cluster finger(const ContactCamera& cam, const Eigen::Vector3f& contact, const Eigen::Vector2f& h, float down_deg, float radius) {
  const Eigen::Vector3f dir(h.x() * std::cos(down_deg * kDeg), h.y() * std::cos(down_deg * kDeg), -std::sin(down_deg * kDeg));
  const Eigen::Vector3f tip = contact + Eigen::Vector3f(0, 0, radius), base = tip - 0.12f * dir;
  perception::Cluster c;
  const Eigen::Vector3f to_tip = tip - cam.position_table;
  const float u0 = cam.focal_px * to_tip.x() / -to_tip.z(), v0 = cam.focal_px * to_tip.y() / -to_tip.z();
  for (int v = -90; v <= 90; ++v)
    for (int u = -90; u <= 90; ++u) {
      const Eigen::Vector3f d = Eigen::Vector3f((std::round(u0) + u) / cam.focal_px, (std::round(v0) + v) / cam.focal_px, -1.0f).normalized();
      const Eigen::Vector3f p = cast(cam.position_table, d, base, tip, radius);
      if (p.allFinite()) c.points_table.push_back(p);
    }
  c.touches_border = true;
  return c;
}

struct Pose {
  float distance;  // metres from the camera's nadir to the contact, along the heading
  float down_deg;
  float radius;
};

// The contact within 1.5 cm of `at` (the touch point: the tip's centroid moved r/2 down the view,
// step 5; on a tip seen end-on up to about a radius and a half behind the contact), or nullptr.
const TouchContact* near(const ContactResult& r, const Eigen::Vector3f& at) {
  for (const TouchContact& c : r.contacts)
    if (c.surface == SurfaceKind::table && (c.point_table - at).norm() < 0.015f) return &c;
  return nullptr;
}

// A steep finger heading away from the camera's nadir, the view running 6-10° from it: a pixel
// row covers 1 / sin of that (6-10 ×) more of the finger's length than seen broadside, and the
// tip — the points within a fingertip radius above the lowest — is a few pixels. Measured on the
// finger its area is a fingertip's, and the contact is found where the finger rests.
TEST(TipFootprint, ASteepFingerSeenAlongItsAxisHasAFingertipSizedTip) {
  const perception::ModelDatabase db;
  const ContactCamera cam;  // above (0, -0.05), 0.95 m up
  const Eigen::Vector2f nadir = cam.position_table.head<2>();
  ContactConfig face_on;
  face_on.min_footprint_sin = 1;  // the pixel's face-on footprint
  int cases = 0, face_on_missed = 0;
  for (const Pose& pose : {Pose{0.22f, 70, 0.008f}, Pose{0.28f, 65, 0.008f}, Pose{0.18f, 70, 0.007f}, Pose{0.30f, 64, 0.009f}, Pose{0.25f, 67, 0.008f}})
    for (int e = 0; e < 8; ++e) {
      const float yaw = 45.0f * static_cast<float>(e) * kDeg;
      const Eigen::Vector2f h(std::cos(yaw), std::sin(yaw));
      const Eigen::Vector2f q = nadir + pose.distance * h;
      const Eigen::Vector3f contact(q.x(), q.y(), 0);
      const perception::Cluster body = finger(cam, contact, h, pose.down_deg, pose.radius);
      const Eigen::Vector3f dir(h.x() * std::cos(pose.down_deg * kDeg), h.y() * std::cos(pose.down_deg * kDeg), -std::sin(pose.down_deg * kDeg));
      const float view_deg = std::acos((contact - cam.position_table).normalized().dot(dir)) / kDeg;
      ASSERT_GT(view_deg, 5.0f);  // the construction: the view runs along the finger
      ASSERT_LT(view_deg, 10.5f);
      const std::string what = "finger at " + std::to_string(pose.distance) + " m, heading " + std::to_string(45 * e) + "°, " +
                               std::to_string(pose.down_deg) + "° down, view " + std::to_string(view_deg) + "° from it";
      const ContactResult r = find_contacts({body}, {}, db, cam);
      const TouchContact* c = near(r, contact);
      ASSERT_NE(c, nullptr) << what << ": rejected small " << r.stats.rejected_small << ", large " << r.stats.rejected_large;
      EXPECT_TRUE(c->has_finger) << what;
      // Its area on the finger: at least the smallest fingertip's, at most the largest.
      EXPECT_GE(c->tip_area, ContactConfig{}.min_tip_area) << what;
      EXPECT_LE(c->tip_area, ContactConfig{}.max_tip_area) << what;
      const ContactResult f = find_contacts({body}, {}, db, cam, face_on);
      face_on_missed += near(f, contact) == nullptr && f.stats.rejected_small > 0;
      ++cases;
    }
  // The same fingers measured face-on: the tips of 2-3 pixels are too small (4 of the 40: the
  // construction reaches the regime the footprint is for; each of those fails the ASSERT above
  // with min_footprint_sin = 1).
  EXPECT_GE(face_on_missed, 1) << face_on_missed << " of " << cases;
}

// A finger seen broadside (30-45° down, heading towards the nadir) has its footprint unchanged:
// its tip's area is the face-on one within the few per cent of the view's slant.
TEST(TipFootprint, AFingerSeenBroadsideKeepsItsFaceOnArea) {
  const perception::ModelDatabase db;
  const ContactCamera cam;
  const Eigen::Vector2f nadir = cam.position_table.head<2>();
  ContactConfig face_on;
  face_on.min_footprint_sin = 1;
  for (float down : {30.0f, 45.0f})
    for (int e = 0; e < 8; ++e) {
      const float yaw = 45.0f * static_cast<float>(e) * kDeg;
      const Eigen::Vector2f h(std::cos(yaw), std::sin(yaw));
      const Eigen::Vector2f q = nadir + 0.2f * h;
      const perception::Cluster body = finger(cam, Eigen::Vector3f(q.x(), q.y(), 0), -h, down, 0.008f);
      const ContactResult r = find_contacts({body}, {}, db, cam), f = find_contacts({body}, {}, db, cam, face_on);
      ASSERT_EQ(r.contacts.size(), 1u) << down << "° heading " << 45 * e;
      ASSERT_EQ(f.contacts.size(), 1u);
      // The view 45-80° from the finger: 1 / sin of it at most 1.41 (30° down: ≤ 1.1).
      EXPECT_GE(r.contacts[0].tip_area, f.contacts[0].tip_area);
      EXPECT_LE(r.contacts[0].tip_area, 1.45f * f.contacts[0].tip_area) << down << "° heading " << 45 * e;
    }
}

}  // namespace
}  // namespace flowput::touch
