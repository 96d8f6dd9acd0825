// Step 9 of find_contacts (docs/TOUCH.md): only where the body ends is a touch. Constructed
// input whose answer is known exactly: a pointing finger on the table and, 5 cm behind its tip and
// 2 cm to the side, a curled finger's knuckle as low over the table as a touching fingertip.
#include <gtest/gtest.h>

#include <cmath>

#include "touch/touch_contacts.hpp"
#include "touch/touch_tracker.hpp"

namespace flowput::touch {
namespace {

constexpr float kPixel = 0.0026f;  // the Kinect v2's pixel footprint at 0.95 m (366 px focal length)
constexpr float kRadius = 0.008f;  // the constructed finger's and knuckle's radius

// The top half of a sphere of kRadius at `centre` (what a camera above sees).
void add_cap(perception::Cluster& c, const Eigen::Vector3f& centre) {
  for (float dx = -kRadius; dx <= kRadius; dx += kPixel)
    for (float dy = -kRadius; dy <= kRadius; dy += kPixel)
      if (dx * dx + dy * dy <= kRadius * kRadius)
        c.points_table.push_back(centre + Eigen::Vector3f(dx, dy, std::sqrt(kRadius * kRadius - dx * dx - dy * dy)));
}

// A hand pointing along +y (heading rotated by `yaw` about z) whose fingertip rests on the table
// at `tip` (x, y); its finger rises back at 50° for 9 cm into an arm 25 cm long. With `knuckle`,
// a curled finger's knuckle `knuckle_gap` above the table, 5 cm behind the tip and 2 cm to the
// side, joined to the palm above it.
perception::Cluster hand(const Eigen::Vector2f& tip, float yaw, bool knuckle, float knuckle_gap) {
  const Eigen::Matrix3f R = Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  const Eigen::Vector3f origin(tip.x(), tip.y(), 0);
  auto at = [&](const Eigen::Vector3f& local) { return Eigen::Vector3f(origin + R * local); };
  perception::Cluster c;
  perception::Cluster local;
  add_cap(local, Eigen::Vector3f(0, 0, kRadius));
  const Eigen::Vector3f back(0, -std::cos(0.87f), std::sin(0.87f));
  for (float s = kPixel; s < 0.09f; s += kPixel)
    for (float w = -kRadius; w <= kRadius; w += kPixel)
      local.points_table.push_back(Eigen::Vector3f(0, 0, kRadius) + s * back + Eigen::Vector3f(w, 0, std::sqrt(kRadius * kRadius - w * w)));
  const Eigen::Vector3f arm0 = Eigen::Vector3f(0, 0, kRadius) + 0.09f * back + Eigen::Vector3f(0, 0, 0.02f);
  for (float s = 0; s < 0.25f; s += kPixel)
    for (float w = -0.02f; w <= 0.02f; w += kPixel) local.points_table.push_back(arm0 + s * back + Eigen::Vector3f(w, 0, 0));
  if (knuckle) {
    const Eigen::Vector3f k(0.02f, -0.05f, kRadius + knuckle_gap);
    add_cap(local, k);
    // Joined to the palm: a column of points rising from the knuckle's top (attached, step 4).
    for (float z = k.z() + kRadius; z < 0.07f; z += kPixel) local.points_table.emplace_back(k.x(), k.y(), z);
  }
  for (const auto& p : local.points_table) c.points_table.push_back(at(p));
  return c;
}

TEST(BodyEnd, ACurledKnuckleBehindTheTouchingFingerIsNoTouch) {
  const perception::ModelDatabase db;
  const ContactCamera camera;  // above (0, -0.05), 0.95 m up
  TouchTracker tracker;
  ContactConfig no_end;
  no_end.end_beyond = 0;  // step 9 off: what the knuckle alone would give
  int cases = 0;
  for (const Eigen::Vector2f& tip : {Eigen::Vector2f(0.0f, -0.1f), Eigen::Vector2f(0.15f, 0.05f), Eigen::Vector2f(-0.2f, -0.15f)})
    for (float yaw : {0.0f, 0.6f, -1.2f, 3.14159f})
      for (float gap : {0.0f, 0.002f}) {
        const perception::Cluster body = hand(tip, yaw, true, gap);
        const Eigen::Vector3f tip3(tip.x(), tip.y(), 0);
        // Without step 9 the knuckle is a pressed contact of its own: the test has something to catch.
        const ContactResult all = find_contacts({body}, {}, db, camera, no_end);
        int knuckles = 0;
        for (const TouchContact& c : all.contacts) knuckles += (c.point_table - tip3).norm() > 0.03f && tracker.pressed(c, true);
        ASSERT_EQ(knuckles, 1) << "the constructed knuckle must look like a touch on its own (yaw " << yaw << ")";
        // With it: exactly the fingertip, within a pixel's footprint of the true contact (as
        // TouchContacts.AFingertipOnTheTableIsFoundUnderItsCentre).
        const ContactResult r = find_contacts({body}, {}, db, camera);
        ASSERT_EQ(r.contacts.size(), 1u) << "yaw " << yaw << " at " << tip.transpose();
        EXPECT_LT((r.contacts[0].point_table - tip3).norm(), kPixel) << "yaw " << yaw;
        EXPECT_GE(r.stats.rejected_not_end, 1);
        // The fingertip is where the body ends: nothing of it lies ahead.
        EXPECT_LE(r.contacts[0].beyond, ContactConfig{}.end_beyond);
        ++cases;
      }
  EXPECT_EQ(cases, 24);
}

TEST(BodyEnd, AFingerAloneKeepsItsTouchAtEveryHeading) {
  // The same hand without the knuckle: step 9 takes nothing away from a fingertip (the body's
  // centroid lies behind it, on the arm, whatever the heading).
  const perception::ModelDatabase db;
  for (float yaw = 0; yaw < 6.28f; yaw += 0.785f) {
    const ContactResult r = find_contacts({hand(Eigen::Vector2f(0.05f, -0.1f), yaw, false, 0)}, {}, db, ContactCamera{});
    ASSERT_EQ(r.contacts.size(), 1u) << "yaw " << yaw;
    EXPECT_EQ(r.stats.rejected_not_end, 0) << "yaw " << yaw;
    EXPECT_LT((r.contacts[0].point_table - Eigen::Vector3f(0.05f, -0.1f, 0)).norm(), kPixel) << "yaw " << yaw;
  }
}

}  // namespace
}  // namespace flowput::touch
