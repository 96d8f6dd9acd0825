// Touches and hovers of the anatomical finger (sim/hand.hpp: bent, tapered, flattened, with a
// nail; 14-20 mm wide per hand and seed) at approach angles from 20° to 70° below the horizontal
// in three bands, from all four table edges (heading ± 20°), on the table and on a box's top and
// side; hovers at 5, 10, 15 and 20 mm over the table and the top. Scored against the simulator's
// contact ground truth. Each angle is drawn within its band per seed; a pose whose hand would lie
// under the table or inside the box at contact is drawn again (as the random benchmark does).
// What is asserted is what holds today (docs/TOUCH.md, "Approach angles"); the targets
// (99 % per class, no hover from 10 mm counted) are not met and are printed per seed.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <string>

#include "sim/hand.hpp"
#include "sim/scenario.hpp"
#include "sim/simulator.hpp"
#include "sim_runner.hpp"

namespace flowput::touch {
namespace {

constexpr float kDeg = 3.14159265f / 180.0f;
const char* const kEdges[] = {"south", "east", "north", "west"};
const Eigen::Vector2f kHeading[] = {{0, 1}, {-1, 0}, {0, -1}, {1, 0}};  // from each edge into the table
const Eigen::Vector2f kBox(0.05f, 0.08f);                                 // box_10x6x3, yaw 0: x ±5 cm, y ±3 cm, 3 cm high
const Eigen::Vector3f kBoxHalf(0.05f, 0.03f, 0.03f);

struct Band {
  float lo, hi;  // degrees below the horizontal
};
const Band kBands[] = {{20, 40}, {40, 55}, {55, 70}};

enum class Where { table, top, side };
const char* name(Where w) { return w == Where::table ? "table" : w == Where::top ? "top" : "side"; }

struct Episode {
  int hand = 0;
  Where where = Where::table;
  int band = -1;        // -1: a hover
  float down_deg = 0;
  float gap = 0;        // metres: 0 touches, > 0 hovers
  sim::TouchSpec spec;
};

// Table-frame contact point and normal of an episode (the box at kBox, yaw 0).
void contact_of(int e, Where w, const Eigen::Vector2f& lateral, Eigen::Vector3f* p, Eigen::Vector3f* n) {
  const Eigen::Vector2f h = kHeading[e];
  if (w == Where::table) {
    const Eigen::Vector2f q = kBox - h * 0.14f + lateral;
    *p = Eigen::Vector3f(q.x(), q.y(), 0), *n = Eigen::Vector3f::UnitZ();
  } else if (w == Where::top) {
    *p = Eigen::Vector3f(kBox.x() + lateral.x() * 0.5f, kBox.y() + lateral.y() * 0.5f, kBoxHalf.z()), *n = Eigen::Vector3f::UnitZ();
  } else {
    // The face the hand comes to, 1.5 cm up.
    const Eigen::Vector2f face = -h.cwiseProduct(kBoxHalf.head<2>());
    *p = Eigen::Vector3f(kBox.x() + face.x(), kBox.y() + face.y(), 0.015f), *n = Eigen::Vector3f(-h.x(), -h.y(), 0);
  }
}

// The whole hand at contact above the table and outside the box (the touching vertex aside).
bool hand_fits(const sim::Scenario& sc, size_t hand, const Eigen::Vector3f& point, const Eigen::Vector3f& normal, const Eigen::Vector3f& dir,
               float gap) {
  const sim::HandSpec& spec = sc.hands[hand];
  const sim::HandGeometry geo = sim::hand_geometry_for(spec.shape, spec.finger_width, sc.seed, hand);
  sim::HandPose pose;
  pose.finger_dir = dir;
  pose.fingertip = point - sim::finger_support(geo, dir, normal) + normal * gap;
  pose.shoulder = sim::shoulder_position(sc, spec, point);
  const TriangleMesh m = sim::hand_mesh(pose, geo);
  const Eigen::Vector3f lo(kBox.x() - kBoxHalf.x(), kBox.y() - kBoxHalf.y(), 0), hi(kBox.x() + kBoxHalf.x(), kBox.y() + kBoxHalf.y(), kBoxHalf.z());
  for (const auto& v : m.vertices) {
    if (v.z() < -1e-4f) return false;
    if ((v - point).norm() > 0.002f && (v.array() > lo.array() + 5e-4f).all() && (v.array() < hi.array() - 5e-4f).all()) return false;
  }
  return true;
}

struct Scene {
  sim::Scenario sc;
  std::vector<Episode> episodes;
};

Scene make_scene(int seed) {
  std::string y = "frames: 1\nseed: " + std::to_string(seed) + "\nobjects:\n  - {name: box, model: box_10x6x3, pose: [" + std::to_string(kBox.x()) +
                  ", " + std::to_string(kBox.y()) + ", 0]}\nhands:\n";
  for (int e = 0; e < 4; ++e) y += std::string("  - {name: ") + kEdges[e] + ", side: " + kEdges[e] + ", offset: 0.05, shape: finger}\n";
  Scene s;
  s.sc = sim::parse_scenario(y, "approach_angle.yaml");
  std::mt19937 rng(static_cast<unsigned>(seed) * 7919u + 1u);
  std::uniform_real_distribution<float> u01(0, 1);
  float t = 0.9f;
  auto add = [&](int e, Where w, int band, float gap) {
    for (int attempt = 0; attempt < 30; ++attempt) {
      const float deg = band >= 0 ? kBands[band].lo + (kBands[band].hi - kBands[band].lo) * u01(rng) : 35 + 25 * u01(rng);
      const float yaw = (u01(rng) - 0.5f) * 40 * kDeg;  // heading ± 20° from the edge's
      const Eigen::Vector2f h = Eigen::Rotation2Df(yaw) * kHeading[e];
      const Eigen::Vector3f dir = Eigen::Vector3f(h.x() * std::cos(deg * kDeg), h.y() * std::cos(deg * kDeg), -std::sin(deg * kDeg)).normalized();
      const Eigen::Vector2f lateral(0.02f * (u01(rng) - 0.5f), 0.02f * (u01(rng) - 0.5f));
      Eigen::Vector3f p, n;
      contact_of(e, w, w == Where::side ? Eigen::Vector2f::Zero() : lateral, &p, &n);
      if (!hand_fits(s.sc, static_cast<size_t>(e), p, n, dir, gap)) continue;
      Episode ep;
      ep.hand = e, ep.where = w, ep.band = band, ep.down_deg = deg, ep.gap = gap;
      sim::TouchSpec& ts = ep.spec;
      if (w == Where::table) {
        ts.target = "table", ts.ray_from = Eigen::Vector3f(p.x(), p.y(), 1.0f), ts.ray_dir = -Eigen::Vector3f::UnitZ();
      } else {
        ts.target = "box";
        const Eigen::Vector3f q(p.x() - kBox.x(), p.y() - kBox.y(), p.z());  // object frame (yaw 0)
        ts.ray_from = w == Where::top ? Eigen::Vector3f(q.x(), q.y(), 1.0f) : Eigen::Vector3f(q - 0.05f * Eigen::Vector3f(-n));
        ts.ray_dir = w == Where::top ? Eigen::Vector3f(-Eigen::Vector3f::UnitZ()) : Eigen::Vector3f(-n);
      }
      ts.start = t, ts.dwell = 0.4f, ts.gap = gap, ts.approach = dir;
      s.sc.hands[static_cast<size_t>(e)].touches.push_back(ts);
      s.episodes.push_back(ep);
      t += 1.6f;
      return;
    }
  };
  for (int e = 0; e < 4; ++e) {
    for (int b = 0; b < 3; ++b)
      for (Where w : {Where::table, Where::top, Where::side}) add(e, w, b, 0);
    for (float gap : {0.005f, 0.01f, 0.015f, 0.02f})
      for (Where w : {Where::table, Where::top}) add(e, w, -1, gap);
  }
  s.sc.frames = static_cast<int>(t * s.sc.fps) + 10;
  return s;
}

// Every contact of a run, frame by frame: its surface, clearance, the default start threshold
// (8 mm + 2 σ) and its tip's points (ANGLE_DEBUG=1 prints them per episode).
std::string contacts_line(const SegmentRun& run) {
  std::string line;
  for (size_t f = 0; f < run.contacts.size(); ++f)
    for (const auto& c : run.contacts[f]) {
      char b[96];
      std::snprintf(b, sizeof b, " [%zu %s cl %.1f thr %.1f tip %d]", f, to_string(c.surface), c.clearance * 1e3, (0.008f + 2 * c.sigma) * 1e3,
                    c.tip_points);
      line += b;
    }
  return line;
}

struct Count {
  int touches = 0, detected = 0;
};

class ApproachAngle : public ::testing::TestWithParam<int> {};

TEST_P(ApproachAngle, TouchesAreFoundAtEveryAngleAndHoversFrom15mmAreNot) {
  Scene s = make_scene(GetParam());
  SimRunner runner(s.sc);
  const bool debug = std::getenv("ANGLE_DEBUG") != nullptr;
  std::map<int, Count> per_band;         // band → counts
  std::map<std::pair<int, std::string>, std::pair<int, int>> hover;  // (gap mm, surface) → (hovers, counted as touches)
  for (const Episode& ep : s.episodes) {
    const std::string what = std::string("seed ") + std::to_string(GetParam()) + ", " + kEdges[ep.hand] + ", " + name(ep.where) + " at " +
                             std::to_string(ep.down_deg) + "°, gap " + std::to_string(ep.gap * 1000) + " mm";
    const int first = runner.frame_of(ep.spec.start) - 6;
    const SegmentRun run = runner.segment(first, runner.frame_of(ep.spec.start + ep.spec.dwell));
    if (ep.gap > 0) {
      int downs = 0;
      for (const TouchEvent& ev : run.events) downs += ev.phase == TouchPhase::down;
      if (debug) std::printf("hover %s: downs %d%s\n", what.c_str(), downs, contacts_line(run).c_str());
      auto& h = hover[{static_cast<int>(std::lround(ep.gap * 1000)), name(ep.where)}];
      ++h.first;
      h.second += downs > 0;
      // 5 mm is below the targets' boundary (docs/TOUCH.md: the hover target claims nothing of a
      // finger nearer than 10 mm): counted, not asserted. From 15 mm no hover goes down; at 10 mm
      // some do (bounded below, the target's limit in docs/TOUCH.md).
      if (ep.gap >= 0.0149f) {
        EXPECT_EQ(downs, 0) << what;
      }
      continue;
    }
    // The frames in contact (this hand's ground truth).
    int first_touching = -1, last_touching = -1;
    for (size_t f = 0; f < run.frames.size(); ++f)
      for (const auto& g : run.frames[f].contacts)
        if (g.hand == ep.hand && g.touching) {
          if (first_touching < 0) first_touching = static_cast<int>(f);
          last_touching = static_cast<int>(f);
        }
    ASSERT_GE(first_touching, 0) << what << ": the simulator has no contact";
    const TouchContactGt* gt = nullptr;
    for (const auto& g : run.frames[static_cast<size_t>(first_touching)].contacts)
      if (g.hand == ep.hand) gt = &g;
    ASSERT_NE(gt, nullptr);
    EXPECT_EQ(gt->surface, ep.where == Where::table ? "table" : "object") << what;
    // Detected: a down on the right surface from 3 frames before the contact (the random
    // benchmark's scorer, touch_eval.hpp) to its last frame, within 3 cm of the contact.
    bool detected = false;
    for (const TouchEvent& ev : run.events) {
      const int frame = runner.frame_of(ev.time_s) - first;
      if (ev.phase != TouchPhase::down || frame < first_touching - 3 || frame > last_touching) continue;
      const bool right_surface = (ev.contact.surface == SurfaceKind::table) == (ep.where == Where::table);
      if (right_surface && (ev.position_table - runner.T_table_sim() * gt->point_table).norm() < 0.03f) detected = true;
    }
    if (debug)
      std::printf("touch %s: detected %d, contact frames %d-%d%s\n", what.c_str(), detected, first_touching, last_touching, contacts_line(run).c_str());
    Count& c = per_band[ep.band];
    ++c.touches;
    c.detected += detected;
    if (!detected) std::printf("missed: %s\n", what.c_str());
  }
  for (const auto& [b, c] : per_band)
    std::printf("seed %d, %2.0f-%2.0f°: %d of %d detected\n", GetParam(), kBands[b].lo, kBands[b].hi, c.detected, c.touches);
  for (const auto& [g, h] : hover) std::printf("seed %d, hover %d mm over the %s: %d of %d counted\n", GetParam(), g.first, g.second.c_str(), h.second, h.first);
  for (int b = 0; b < 3; ++b) {
    // Every band is populated: the draws fit a hand at every angle and edge.
    EXPECT_GE(per_band[b].touches, 8) << "band " << b;
    // At least 80 % per band and seed (measured over seeds 31-33: 20-40° 30 of 32, 40-55° 36 of
    // 36, 55-70° 35 of 36; the misses are shallow touches on the top and steep ones, the limits
    // in docs/TOUCH.md). A floor against regressions, not the 99 %.
    EXPECT_GE(5 * per_band[b].detected, 4 * per_band[b].touches) << "band " << b << ": " << per_band[b].detected << " of " << per_band[b].touches;
  }
  // 10 mm over the table: at most one of the four hands (measured 0, 1, 1 over seeds 31-33; over
  // the top 1, 2, 3 of 4, not bounded here). The target is none (docs/TOUCH.md, known limits).
  EXPECT_LE((hover[{10, "table"}].second), 1);
}

INSTANTIATE_TEST_SUITE_P(Seeds, ApproachAngle, ::testing::Values(31, 32, 33));

}  // namespace
}  // namespace flowput::touch
