// Touch contacts, tracking, regions and evaluation on constructed input, where the right answer
// is known exactly.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "core/error.hpp"
#include "sim/depth_noise.hpp"
#include "sim/shapes.hpp"
#include "touch/touch_contacts.hpp"
#include "touch/touch_eval.hpp"
#include "touch/touch_regions.hpp"
#include "touch/touch_tracker.hpp"

namespace flowput::touch {
namespace {

constexpr float kPixel = 0.0026f;  // the Kinect v2's pixel footprint at 0.95 m (366 px focal length)

// An arm rising from `from` to the camera's image border: free points far from every surface.
void add_arm(perception::Cluster& c, const Eigen::Vector3f& from, const Eigen::Vector3f& dir) {
  for (float s = 0; s < 0.25f; s += kPixel)
    for (float w = -0.02f; w <= 0.02f; w += kPixel) c.points_table.push_back(from + s * dir.normalized() + Eigen::Vector3f(w, 0, 0));
}

// The top half of a fingertip sphere (what a camera above sees) resting on the table at (x, y),
// with its finger going back along -y and up at 50°.
perception::Cluster fingertip_on_table(float x, float y, float gap) {
  const float r = 0.008f;
  perception::Cluster c;
  const Eigen::Vector3f centre(x, y, r + gap);
  for (float dx = -r; dx <= r; dx += kPixel)
    for (float dy = -r; dy <= r; dy += kPixel)
      if (dx * dx + dy * dy <= r * r) c.points_table.push_back(centre + Eigen::Vector3f(dx, dy, std::sqrt(r * r - dx * dx - dy * dy)));
  const Eigen::Vector3f dir(0, -std::cos(0.87f), std::sin(0.87f));
  for (float s = kPixel; s < 0.09f; s += kPixel)
    for (float w = -r; w <= r; w += kPixel) c.points_table.push_back(centre + s * dir + Eigen::Vector3f(w, 0, std::sqrt(r * r - w * w)));
  add_arm(c, centre + 0.09f * dir + Eigen::Vector3f(0, 0, 0.02f), dir);
  return c;
}

TEST(TouchContacts, AFingertipOnTheTableIsFoundUnderItsCentre) {
  const perception::ModelDatabase db;
  const ContactResult r = find_contacts({fingertip_on_table(0.1f, -0.2f, 0)}, {}, db, ContactCamera{});
  ASSERT_EQ(r.contacts.size(), 1u);
  const TouchContact& c = r.contacts[0];
  EXPECT_EQ(c.surface, SurfaceKind::table);
  // Within a pixel's footprint (2.6 mm) of the true contact point under the sphere's centre.
  EXPECT_LT((c.point_table - Eigen::Vector3f(0.1f, -0.2f, 0)).norm(), kPixel);
  // The sphere's lowest visible points are at its equator, one radius up — a little higher on a
  // 2.6 mm grid, whose outermost samples sit inside the equator (up to 3 mm higher).
  EXPECT_GE(c.clearance, 0.008f - 1e-4f);
  EXPECT_LE(c.clearance, 0.011f);
  // The finger runs back along -y and up: its direction points at the tip (+y, down).
  ASSERT_TRUE(c.has_finger);
  EXPECT_GT(c.finger_dir.dot(Eigen::Vector3f(0, std::cos(0.87f), -std::sin(0.87f))), 0.9f);
  TouchTracker tracker;
  EXPECT_TRUE(tracker.pressed(c, true));
}

TEST(TouchContacts, APalmFlatOnTheTableIsNotATouch) {
  // A 9 × 9 cm palm whose top is 10 mm above the table (the camera sees only its top), arm attached.
  perception::Cluster palm;
  for (float x = -0.045f; x <= 0.045f; x += kPixel)
    for (float y = -0.045f; y <= 0.045f; y += kPixel) palm.points_table.emplace_back(x, y, 0.010f);
  add_arm(palm, Eigen::Vector3f(0, -0.05f, 0.03f), Eigen::Vector3f(0, -1, 0.5f));
  const perception::ModelDatabase db;
  const ContactResult r = find_contacts({palm}, {}, db, ContactCamera{});
  EXPECT_TRUE(r.contacts.empty());
  EXPECT_GE(r.stats.rejected_large, 1) << "rejected for its size, not missed";
}

TEST(TouchContacts, EmptyAndFarBodiesGiveNothingAndNoError) {
  const perception::ModelDatabase db;
  perception::Cluster empty, far;
  add_arm(far, Eigen::Vector3f(0, 0, 0.2f), Eigen::Vector3f(0, -1, 0.3f));
  const ContactResult r = find_contacts({empty, far}, {}, db, ContactCamera{});
  EXPECT_TRUE(r.contacts.empty());
  EXPECT_EQ(r.stats.candidate_points, 0);
  TouchTracker tracker;
  EXPECT_TRUE(tracker.update(r.contacts, {empty, far}, 0.0).empty());
  EXPECT_TRUE(find_contacts({}, {}, db, ContactCamera{}).contacts.empty());
}

TEST(TouchContacts, AFingertipHoveringIsACandidateButNotPressed) {
  const perception::ModelDatabase db;
  TouchTracker tracker;
  for (float gap : {0.010f, 0.015f}) {
    const ContactResult r = find_contacts({fingertip_on_table(0, -0.2f, gap)}, {}, db, ContactCamera{});
    ASSERT_EQ(r.contacts.size(), 1u) << gap;
    EXPECT_GE(r.contacts[0].clearance, 0.008f + gap - 1e-4f);  // as above, raised by the gap
    EXPECT_LE(r.contacts[0].clearance, 0.011f + gap);
    EXPECT_FALSE(tracker.pressed(r.contacts[0], true)) << "hovering " << gap * 1e3 << " mm";
  }
}

TEST(TouchContacts, ObjectPointsOnItsSurfaceAreSetAsideAndTouchesOnItCount) {
  // A tracked 10 × 6 × 3 cm box: its top's points belong to the body cluster (a touching hand
  // merges with the object) and must not count; a fingertip on the top must.
  perception::ModelDatabase db;
  db.add(perception::ObjectModel("box", sim::box(0.10f, 0.06f, 0.03f)));
  perception::TrackedObject obj;
  obj.id = 7;
  obj.model = 0;
  obj.model_name = "box";
  obj.T_table_object = planar_pose(0.2f, 0.0f, 0.0f, 0.3f);
  perception::Cluster body = fingertip_on_table(0, 0, 0);
  for (auto& p : body.points_table) p = obj.T_table_object * (p + Eigen::Vector3f(0, 0, 0.03f));
  for (float x = -0.05f; x <= 0.05f; x += kPixel)
    for (float y = -0.03f; y <= 0.03f; y += kPixel) body.points_table.push_back(obj.T_table_object * Eigen::Vector3f(x, y, 0.03f));
  const ContactResult r = find_contacts({body}, {obj}, db, ContactCamera{});
  ASSERT_EQ(r.contacts.size(), 1u);
  const TouchContact& c = r.contacts[0];
  EXPECT_EQ(c.surface, SurfaceKind::object);
  EXPECT_EQ(c.object_id, 7);
  // In the object frame, under the fingertip's centre on the top (the 2 mm sample spacing).
  EXPECT_LT((c.point_object - Eigen::Vector3f(0, 0, 0.03f)).norm(), kPixel);
  EXPECT_GT(c.normal_table.z(), 0.99f);
  EXPECT_GT(r.stats.explained_points, 500);
  // A model index outside the database is a programming error.
  obj.model = 3;
  EXPECT_THROW(find_contacts({body}, {obj}, db, ContactCamera{}), std::invalid_argument);
}

// What a camera above sees of a finger's end: the points of a capsule (a sphere of radius r at
// `centre` and a shaft of radius r back along -dir, 4 cm long) whose outward normal faces up,
// on a 1.5 mm grid of the sphere's angles and the shaft's length, with Gaussian noise `noise`.
std::vector<Eigen::Vector3f> capsule_end_points(const Eigen::Vector3f& centre, const Eigen::Vector3f& dir, float r, float noise) {
  std::mt19937 rng(7);
  std::normal_distribution<float> gauss(0.0f, noise);
  const Eigen::Vector3f d = dir.normalized(), a = d.unitOrthogonal(), b = d.cross(a);
  std::vector<Eigen::Vector3f> out;
  auto add = [&](const Eigen::Vector3f& p, const Eigen::Vector3f& n) {
    if (n.z() > 0.05f) out.push_back(p + Eigen::Vector3f(gauss(rng), gauss(rng), gauss(rng)));
  };
  const float step = 0.0015f / r;  // radians for 1.5 mm on the surface
  for (float th = 0; th < 1.5708f; th += step)  // the cap: th from the finger's axis
    for (float ph = 0; ph < 6.2832f; ph += step / std::max(std::sin(th), step)) {
      const Eigen::Vector3f n = std::cos(th) * d + std::sin(th) * (std::cos(ph) * a + std::sin(ph) * b);
      add(centre + r * n, n);
    }
  for (float s = 0.0015f; s < 0.04f; s += 0.0015f)
    for (float ph = 0; ph < 6.2832f; ph += step) {
      const Eigen::Vector3f n = std::cos(ph) * a + std::sin(ph) * b;
      add(centre - s * d + r * n, n);
    }
  return out;
}

TEST(TouchContacts, AFittedCapsuleEndRecoversTheFingertipCentre) {
  // A finger 50° down towards +y, its 8 mm tip's centre at c; 0.5 mm noise per point (the
  // simulator's Kinect at 1 m: ≈ 1.3 mm along the view, less across). Started 3-5 mm off.
  const Eigen::Vector3f c(0.02f, -0.01f, 0.0165f), dir(0.0f, std::cos(0.87f), -std::sin(0.87f));
  const std::vector<Eigen::Vector3f> pts = capsule_end_points(c, dir, 0.008f, 0.0005f);
  ASSERT_GT(pts.size(), 200u);
  const Eigen::Vector3f start = c + Eigen::Vector3f(0.003f, -0.002f, 0.004f);
  // Radius known: a least-squares fit of a few hundred points with 0.5 mm noise has a centre
  // error of ≈ 0.05 mm; 0.3 mm leaves room for the cap's uneven sampling, and is 10× below the
  // 3-5 mm the start is off.
  const FingertipFit known = fit_fingertip(pts, start, dir, 0.008f);
  ASSERT_TRUE(known.ok);
  EXPECT_LT((known.centre - c).norm(), 3e-4f) << known.centre.transpose();
  EXPECT_LT(known.rms, 8e-4f);  // the noise's 0.5 mm × √3 components' share along the normal (≈ 0.5 mm)
  EXPECT_GT(known.cap_points, 20);
  // Radius fitted from a wrong 9 mm: only the upper half is seen, so radius and the centre's
  // height trade off a little; still within 0.5 mm, and the radius within 0.3 mm.
  const FingertipFit free = fit_fingertip(pts, start, dir, 0.009f, 10, 0.0025f, 0.01f, true);
  ASSERT_TRUE(free.ok);
  EXPECT_LT((free.centre - c).norm(), 5e-4f) << free.centre.transpose();
  EXPECT_NEAR(free.radius, 0.008f, 3e-4f);
  // Too few points, or a start farther than max_shift: not ok, the centre stays at the start.
  const FingertipFit few = fit_fingertip({pts.begin(), pts.begin() + 5}, start, dir, 0.008f);
  EXPECT_FALSE(few.ok);
  EXPECT_EQ(few.centre, start);
  const FingertipFit far = fit_fingertip(pts, c + Eigen::Vector3f(0.02f, 0, 0), dir, 0.008f, 6, 0.0025f, 0.01f);
  EXPECT_FALSE(far.ok);
}

TEST(DepthSigma, TheTableFollowsTheNoiseModel) {
  const DepthNoiseConfig cfg;
  DepthSigmaTable t;
  t.samples = axial_sigma_table(cfg, 0.5f, 4.5f, 17);
  for (float z : {0.6f, 0.95f, 1.7f, 3.3f}) EXPECT_NEAR(t(z), axial_sigma(cfg, z, 1, 0), 1e-6f) << z;  // σ is linear in z
  // The default table is the simulator's Kinect v2 model within 3 % (its samples are rounded).
  const DepthSigmaTable def;
  for (float z : {0.6f, 0.95f, 1.7f, 3.3f}) EXPECT_NEAR(def(z), axial_sigma(cfg, z, 1, 0), 0.03f * axial_sigma(cfg, z, 1, 0)) << z;
  EXPECT_THROW(DepthSigmaTable{{}}(1.0f), std::invalid_argument);
}

// A synthetic contact on the table at `p` with clearance `cl` (σ 2.5 mm).
TouchContact contact_at(const Eigen::Vector3f& p, float cl, int body = 0) {
  TouchContact c;
  c.body = body;
  c.point_table = c.point_object = p;
  c.fingertip_table = p + Eigen::Vector3f(0, 0, 0.008f);
  c.clearance = cl;
  c.sigma = 0.0025f;
  return c;
}

std::vector<perception::Cluster> bodies_at(std::initializer_list<Eigen::Vector3f> centres) {
  std::vector<perception::Cluster> b;
  for (const auto& c : centres) {
    b.emplace_back();
    b.back().points_table.push_back(c);
  }
  return b;
}

TEST(TouchTracker, OneIdThroughAFastSwipeWithoutLag) {
  // A finger swiping at 1 m/s over the table for 20 frames (3.3 cm a frame at 30 Hz).
  TouchTracker tracker;
  std::vector<TouchEvent> all;
  const double dt = 1 / 30.0;
  int lag_checked = 0;
  for (int i = 0; i < 24; ++i) {
    const Eigen::Vector3f p(-0.3f + static_cast<float>(i * dt), 0, 0);
    const auto contacts = i < 22 ? std::vector<TouchContact>{contact_at(p, 0.008f)} : std::vector<TouchContact>{};
    for (auto& e : tracker.update(contacts, bodies_at({{p.x(), -0.3f, 0.2f}}), i * dt)) {
      all.push_back(e);
      if (e.phase == TouchPhase::move && i > 8 && i < 22) {
        // The One-Euro filter at speed: under 5 mm behind (an exponential filter with the
        // resting cut-off of 1 Hz would lag by ~15 cm).
        EXPECT_LT((e.position_table - p).norm(), 0.005f) << "frame " << i;
        ++lag_checked;
      }
    }
  }
  // The lag is checked in every frame 9-21: one move event each (the finger moves 3.3 cm a frame).
  EXPECT_EQ(lag_checked, 13);
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all.front().phase, TouchPhase::down);
  EXPECT_EQ(all.back().phase, TouchPhase::up);
  for (const auto& e : all) EXPECT_EQ(e.touch_id, all.front().touch_id);
  EXPECT_EQ(std::count_if(all.begin(), all.end(), [](const TouchEvent& e) { return e.phase == TouchPhase::down; }), 1);
}

TEST(TouchTracker, SmoothsAFingerAtRest) {
  // ±2 mm of alternating noise on a resting finger: the filter cuts it well below that.
  TouchTracker tracker;
  float worst = 0;
  int late = 0;  // events of frames 21-59, the ones the worst case is taken over
  for (int i = 0; i < 60; ++i) {
    const Eigen::Vector3f p(0.002f * (i % 2 ? 1.0f : -1.0f), 0, 0);
    for (const auto& e : tracker.update({contact_at(p, 0.008f)}, bodies_at({{0, -0.3f, 0.2f}}), i / 30.0))
      if (i > 20) worst = std::max(worst, std::abs(e.position_table.x())), ++late;
  }
  // The touch stays down and reports every frame, so the worst case covers all 39 late frames
  // (without events it would be 0 and pass).
  EXPECT_EQ(late, 39);
  EXPECT_LT(worst, 0.001f);
}

TEST(TouchTracker, OneNoisyFrameNeitherStartsNorEndsATouch) {
  TouchTracker tracker;
  const Eigen::Vector3f p(0, -0.2f, 0);
  const auto body = bodies_at({{0, -0.4f, 0.2f}});
  int downs = 0, ups = 0;
  auto step = [&](float cl, int i) {
    for (const auto& e : tracker.update({contact_at(p, cl)}, body, i / 30.0)) downs += e.phase == TouchPhase::down, ups += e.phase == TouchPhase::up;
  };
  step(0.030f, 0);
  step(0.008f, 1);  // one pressed frame alone
  step(0.030f, 2);
  EXPECT_EQ(downs, 0);
  step(0.008f, 3);
  step(0.008f, 4);
  EXPECT_EQ(downs, 1);
  step(0.030f, 5);  // one released frame alone
  step(0.008f, 6);
  EXPECT_EQ(ups, 0);
  // Hysteresis: between the start and the release thresholds (8 + 2σ and 8 + 3.5σ mm) a touch
  // stays down…
  step(0.015f, 7);
  step(0.015f, 8);
  EXPECT_EQ(ups, 0);
  // …and it ends after two released frames.
  step(0.030f, 9);
  step(0.030f, 10);
  EXPECT_EQ(ups, 1);
  // A finger between the thresholds does not start a touch.
  for (int i = 11; i < 20; ++i) step(0.015f, i);
  EXPECT_EQ(downs, 1);
}

TEST(TouchTracker, ATouchWhoseContactMissesAFrameKeepsItsIdAndDoesNotJumpToAnotherFinger) {
  // One hand: its index finger touches at the origin; a second finger of the same hand comes
  // down 6 cm away (farther than a finger moves in a frame: TouchTrackerConfig::match_distance)
  // in the one frame the index finger's contact is missing (a dropped frame of its fingertip).
  // The index finger's touch survives that frame (frames_to_up = 2) and keeps its id and its
  // place; the other finger becomes a touch of its own.
  TouchTracker tracker;
  ASSERT_LT(tracker.config().match_distance, 0.06f);
  const auto body = bodies_at({{0.03f, -0.3f, 0.2f}});
  const Eigen::Vector3f index(0, 0, 0), other(0.06f, 0, 0);
  std::vector<TouchEvent> all;
  auto step = [&](const std::vector<TouchContact>& c, int i) {
    for (const auto& e : tracker.update(c, body, i / 30.0)) all.push_back(e);
  };
  for (int i = 0; i < 4; ++i) step({contact_at(index, 0.008f)}, i);
  ASSERT_EQ(all.size(), 3u) << "down at the 2nd pressed frame, then moves";
  const int id = all.front().touch_id;
  all.clear();
  step({contact_at(other, 0.008f)}, 4);  // the index finger's contact is missing here
  for (int i = 5; i < 9; ++i) step({contact_at(index, 0.008f), contact_at(other, 0.008f)}, i);
  int index_events = 0, other_downs = 0;
  for (const auto& e : all) {
    EXPECT_NE(e.phase, TouchPhase::up) << "no touch ends: one missing frame is not a lift-off";
    if (e.touch_id == id) {
      ++index_events;
      EXPECT_EQ(e.phase, TouchPhase::move);
      // The reported point stays where the finger is (smoothed: exactly the same input each frame).
      EXPECT_LT((e.position_table - index).norm(), 1e-6f) << "touch " << id << " moved towards the other finger";
    } else {
      other_downs += e.phase == TouchPhase::down;
      EXPECT_LT((e.position_table - other).norm(), 1e-6f);
    }
  }
  EXPECT_EQ(index_events, 4) << "the index finger's touch moves on in each frame it is seen again";
  EXPECT_EQ(other_downs, 1) << "the second finger is a touch of its own";
  EXPECT_EQ(tracker.active_touches(), 2);
}

TEST(TouchTracker, AFingertipUnseenForTwoFramesDoesNotLiftAndComeDownAgain) {
  // A resting finger whose contact find_contacts drops for two frames (its tip read too large,
  // its body's end elsewhere) while its points are still there: it has not lifted, so its touch
  // neither ends nor comes down a second time. It has lifted when its contact is seen above the
  // release threshold, or when its fingertip's points are gone: up after frames_to_up frames.
  TouchTracker tracker;
  const TouchTrackerConfig& cfg = tracker.config();
  ASSERT_GE(cfg.frames_to_up_unseen, 3);
  const Eigen::Vector3f p(0.1f, 0.05f, 0);
  auto hand = bodies_at({{0.1f, -0.2f, 0.2f}});
  hand[0].points_table.push_back(p + Eigen::Vector3f(0.002f, 0, 0.01f));  // on the fingertip
  const auto arm_only = bodies_at({{0.1f, -0.2f, 0.2f}});
  int downs = 0, ups = 0, frame = 0;
  std::set<int> ids;
  auto step = [&](const std::vector<TouchContact>& c, const std::vector<perception::Cluster>& b) {
    for (const auto& e : tracker.update(c, b, frame++ / 30.0)) downs += e.phase == TouchPhase::down, ups += e.phase == TouchPhase::up, ids.insert(e.touch_id);
  };
  for (int i = 0; i < 5; ++i) step({contact_at(p, 0.006f)}, hand);
  step({}, hand);
  step({}, hand);
  for (int i = 0; i < 5; ++i) step({contact_at(p, 0.006f)}, hand);
  EXPECT_EQ(downs, 1);
  EXPECT_EQ(ups, 0);
  EXPECT_EQ(ids.size(), 1u);
  step({contact_at(p, 0.03f)}, hand);  // lifting: seen 3 cm up twice
  step({contact_at(p, 0.03f)}, hand);
  EXPECT_EQ(ups, 1);
  // No contact while its points stay: up after frames_to_up_unseen frames, not before.
  for (int i = 0; i < 4; ++i) step({contact_at(p, 0.006f)}, hand);
  ASSERT_EQ(downs, 2);
  for (int i = 1; i < cfg.frames_to_up_unseen; ++i) step({}, hand);
  EXPECT_EQ(ups, 1);
  step({}, hand);
  EXPECT_EQ(ups, 2);
  // No contact and the fingertip gone: up after frames_to_up.
  for (int i = 0; i < 4; ++i) step({contact_at(p, 0.006f)}, hand);
  ASSERT_EQ(downs, 3);
  for (int i = 0; i < cfg.frames_to_up; ++i) step({}, arm_only);
  EXPECT_EQ(ups, 3);
}

TEST(TouchTracker, ATouchSurvivesItsBodySplitting) {
  // A hand touching the table; its body cluster splits: a piece of the arm stays near the old
  // centroid and is listed first, the hand's part (with the fingertip) has its centroid 12 or
  // 30 cm away (beyond body_match_distance). The touch stays with the fingertip: one down, no
  // up, one id, and no other body takes it.
  for (const float jump : {0.12f, 0.30f}) {
    TouchTracker tracker;
    const Eigen::Vector3f p(-0.2f, 0.1f, 0), c0(-0.2f, -0.15f, 0.25f);
    int downs = 0, ups = 0, frame = 0;
    std::set<int> ids;
    auto step = [&](const std::vector<perception::Cluster>& bodies, int body) {
      for (const auto& e : tracker.update({contact_at(p, 0.006f, body)}, bodies, frame++ / 30.0))
        downs += e.phase == TouchPhase::down, ups += e.phase == TouchPhase::up, ids.insert(e.touch_id);
    };
    for (int i = 0; i < 5; ++i) step(bodies_at({c0}), 0);
    const Eigen::Vector3f piece = c0 + Eigen::Vector3f(0, -0.05f, 0.02f), hand = c0 + Eigen::Vector3f(0, jump, -0.05f);
    ASSERT_LT((piece - c0).norm(), (hand - c0).norm());
    for (int i = 0; i < 8; ++i) step(bodies_at({piece, hand}), 1);
    EXPECT_EQ(downs, 1) << jump;
    EXPECT_EQ(ups, 0) << jump;
    EXPECT_EQ(ids.size(), 1u) << jump;
  }
}

TEST(TouchTracker, TwoHandsKeepTheirTouchesApart) {
  // Two fingers of two hands 3 cm apart (within one touch's matching distance): each touch stays
  // with its own body.
  TouchTracker tracker;
  std::map<int, std::set<int>> bodies_of_touch;
  for (int i = 0; i < 10; ++i) {
    const float s = 0.003f * static_cast<float>(i);
    const auto contacts = std::vector<TouchContact>{contact_at({s, 0, 0}, 0.008f, 0), contact_at({0.03f - s, 0, 0}, 0.008f, 1)};
    for (const auto& e : tracker.update(contacts, bodies_at({{-0.1f, -0.4f, 0.2f}, {0.1f, 0.4f, 0.2f}}), i / 30.0))
      bodies_of_touch[e.touch_id].insert(e.body_id);
  }
  ASSERT_EQ(bodies_of_touch.size(), 2u);
  std::set<int> all;
  for (const auto& [id, b] : bodies_of_touch) {
    EXPECT_EQ(b.size(), 1u);
    all.insert(*b.begin());
  }
  EXPECT_EQ(all.size(), 2u);
}

TEST(TouchRegions, VolumesTrianglesAndSamplesAndTheFirstMatchWins) {
  const RegionSet set = parse_regions(R"({"format_version": 1, "model": "m", "unit": "mm", "regions": [
      {"name": "a", "boxes": [{"min": [0, 0, 0], "max": [10, 10, 10]}]},
      {"name": "b", "spheres": [{"center": [5, 5, 5], "radius": 20}], "triangles": [3]},
      {"name": "c", "samples": [42]}]})",
                                      "t.json");
  EXPECT_EQ(set.region_at({0.005f, 0.005f, 0.005f}), "a");       // in both a and b: a is first
  EXPECT_EQ(set.region_at({0.005f, 0.005f, 0.02f}), "b");        // only in b's sphere (mm → m)
  EXPECT_EQ(set.region_at({1, 1, 1}, -1, 3), "b");               // by triangle
  EXPECT_EQ(set.region_at({1, 1, 1}, 42, -1), "c");              // by sample
  EXPECT_EQ(set.region_at({1, 1, 1}, 41, 2), "");
  // Written and read back: the same answers.
  const RegionSet back = parse_regions(regions_to_json(set), "back.json");
  ASSERT_EQ(back.regions.size(), 3u);
  EXPECT_EQ(back.region_at({0.005f, 0.005f, 0.02f}), "b");
  EXPECT_NEAR(back.regions[1].spheres[0].radius, 0.02f, 1e-7f);
}

TEST(TouchRegions, BadFilesNameWhatAndWhere) {
  auto error_of = [](const std::string& text) {
    try {
      parse_regions(text, "r.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of(R"({"regions": [{"name": "a", "box": []}]})").find("regions[0]: unknown key 'box'"), std::string::npos);
  EXPECT_NE(error_of(R"({"regions": [{"name": "a"}]})").find("names no triangles"), std::string::npos);
  EXPECT_NE(error_of(R"({"unit": "ft", "regions": []})").find("r.json: unit"), std::string::npos);
  EXPECT_NE(error_of(R"({"regions": [{"name": "a", "boxes": [{"min": [1, 0, 0], "max": [0, 1, 1]}]}]})").find("min must not exceed max"),
            std::string::npos);
  EXPECT_NE(error_of(R"({"regions": [{"name": "a", "triangles": [-1]}]})").find("triangles[0]"), std::string::npos);
  EXPECT_NE(error_of("{not json").find("not valid JSON"), std::string::npos);
}

TEST(TouchRegions, TheShippedCarFileMatchesTheCarsLayout) {
  // scenarios/regions/toy_car.regions.json was made with `flowput regions` from ToyCarLayout's
  // numbers; the roof's centre, the top of each wheel and the bonnet's front are where they say.
  std::ifstream in(std::string(FLOWPUT_SOURCE_DIR) + "/scenarios/regions/toy_car.regions.json");
  std::stringstream ss;
  ss << in.rdbuf();
  const RegionSet set = parse_regions(ss.str(), "toy_car.regions.json");
  const sim::ToyCarLayout car;
  EXPECT_EQ(set.region_at({(car.roof_x_min + car.roof_x_max) / 2, 0, car.roof_z_min + 0.002f}), "roof");
  for (float sx : {-1.0f, 1.0f})
    for (float sy : {-1.0f, 1.0f})
      EXPECT_EQ(set.region_at({sx * car.wheel_x, sy * (car.wheel_inner_y + car.width / 2) / 2, 2 * car.wheel_radius}), "tire") << sx << sy;
  EXPECT_EQ(set.region_at({car.length / 2 - 0.005f, 0, 0.015f}), "bonnet");
  EXPECT_EQ(set.region_at({-car.length / 2 + 0.005f, 0, 0.015f}), "");
}

TEST(TouchEval, CountsLatencyAndErrorExactly) {
  // Two ground-truth touches (frames 10–19 on the table, 40–49 on a side) and three tracked
  // touches: one 1 frame late and 1 mm off in x, one on time and 2 mm off in z, one false.
  std::vector<GtContactRecord> gt;
  for (int f = 10; f < 20; ++f) gt.push_back({f, 0, true, "table", {0.1f, 0, 0}, ""});
  for (int f = 40; f < 50; ++f) gt.push_back({f, 0, true, "side", {0.2f, 0, 0.01f}, ""});
  std::vector<EventRecord> ev;
  ev.push_back({11, 1, "down", {0.101f, 0, 0}, ""});
  for (int f = 12; f < 22; ++f) ev.push_back({f, 1, "move", {0.101f, 0, 0}, ""});
  ev.push_back({22, 1, "up", {0.101f, 0, 0}, ""});
  ev.push_back({40, 2, "down", {0.2f, 0, 0.012f}, ""});
  for (int f = 41; f < 50; ++f) ev.push_back({f, 2, "move", {0.2f, 0, 0.012f}, ""});
  ev.push_back({51, 2, "up", {0.2f, 0, 0.012f}, ""});
  ev.push_back({70, 3, "down", {0.5f, 0, 0}, ""});
  const TouchEvalResult r = evaluate_touches(gt, ev);
  EXPECT_EQ(r.touches, 2);
  EXPECT_EQ(r.detected, 2);
  EXPECT_EQ(r.false_touches, 1);
  EXPECT_EQ(r.surfaces.at("table").latency_down, std::vector<int>{1});
  EXPECT_EQ(r.surfaces.at("table").latency_up, std::vector<int>{2});  // up at 22, contact ended after 19
  EXPECT_NEAR(r.surfaces.at("table").mean_error().x(), 0.001f, 1e-6f);
  EXPECT_NEAR(r.surfaces.at("side").mean_error().z(), 0.002f, 1e-6f);
  EXPECT_EQ(r.surfaces.at("side").latency_down, std::vector<int>{0});
}

TEST(TouchEval, AnEarlyDownCountsOnlyWhereTheFingertipWasWithinEarlyGap) {
  // Two touches (frames 10-19 and 40-49), each approached over the 8 frames before it with the
  // fingertip's gap along the normal falling 2 mm a frame (16 mm 8 frames before, 2 mm 1 before).
  // Each gets a down 5 frames early, the first while its gap was 10 mm, the second at the same
  // frame offset but on an approach twice as steep (20 mm). Frames only: both downs are false and
  // both touches missed. With early_gap 10 mm: the first detects its touch (latency -5), the
  // second is still false and its touch missed.
  std::vector<GtContactRecord> gt;
  for (int t = 0; t < 2; ++t) {
    const int first = t == 0 ? 10 : 40;
    const float per_frame = t == 0 ? 0.002f : 0.004f;
    const Eigen::Vector3f p(0.1f + 0.2f * static_cast<float>(t), 0, 0);
    for (int f = first - 8; f < first; ++f) gt.push_back({f, 0, false, "table", p, "", per_frame * static_cast<float>(first - f)});
    for (int f = first; f < first + 10; ++f) gt.push_back({f, 0, true, "table", p, "", 0.0f});
  }
  std::vector<EventRecord> ev;
  for (int t = 0; t < 2; ++t) {
    const int first = t == 0 ? 10 : 40;
    const Eigen::Vector3f p(0.1f + 0.2f * static_cast<float>(t), 0, 0);
    ev.push_back({first - 5, t + 1, "down", p, ""});
    ev.push_back({first + 11, t + 1, "up", p, ""});
  }
  const TouchEvalResult frames_only = evaluate_touches(gt, ev);
  EXPECT_EQ(frames_only.detected, 0);
  EXPECT_EQ(frames_only.false_touches, 2);
  TouchEvalConfig cfg;
  cfg.early_gap = 0.0101f;  // 10 mm, and float rounding of 5 × 2 mm
  const TouchEvalResult by_gap = evaluate_touches(gt, ev, cfg);
  EXPECT_EQ(by_gap.detected, 1);
  EXPECT_EQ(by_gap.false_touches, 1);
  EXPECT_EQ(by_gap.false_touch_frames, std::vector<int>{35});
  EXPECT_EQ(by_gap.false_touch_ids, std::vector<int>{2});  // the second touch's (its id, not the first one's)
  EXPECT_EQ(frames_only.false_touch_ids, (std::vector<int>{1, 2}));
  EXPECT_EQ(by_gap.surfaces.at("table").latency_down, std::vector<int>{-5});
}

TEST(TouchEval, ScoresRegionNamesOfDetectedTouches) {
  // Four ground-truth touches: on the roof, on a tire, on the roof again and on no region. The
  // tracked touches name the roof (right), the roof (wrong: a tire), nothing (wrong: the roof)
  // and nothing (not scored: neither side names a region). A false touch naming a region does not
  // count (it detects nothing).
  std::vector<GtContactRecord> gt;
  const char* gt_region[] = {"roof", "tire", "roof", ""};
  const char* ev_region[] = {"roof", "roof", "", ""};
  std::vector<EventRecord> ev;
  for (int t = 0; t < 4; ++t) {
    const Eigen::Vector3f p(0.1f * static_cast<float>(t), 0, 0);
    for (int f = 10 + 30 * t; f < 20 + 30 * t; ++f) gt.push_back({f, 0, true, "object", p, gt_region[t]});
    ev.push_back({10 + 30 * t, t + 1, "down", p, ev_region[t]});
    ev.push_back({21 + 30 * t, t + 1, "up", p, ev_region[t]});
  }
  ev.push_back({200, 9, "down", {0.9f, 0, 0}, "roof"});
  const TouchEvalResult r = evaluate_touches(gt, ev);
  EXPECT_EQ(r.detected, 4);
  EXPECT_EQ(r.false_touches, 1);
  EXPECT_EQ(r.region_touches, 3);
  EXPECT_EQ(r.region_correct, 1);
  EXPECT_EQ(r.surfaces.at("object").region_touches, 3);
  EXPECT_EQ(r.surfaces.at("object").region_correct, 1);
}

}  // namespace
}  // namespace flowput::touch
