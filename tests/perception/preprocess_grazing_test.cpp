#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>

#include "brute_heights.hpp"
#include "core/depth_cloud.hpp"
#include "perception/preprocess.hpp"
#include "sim/simulator.hpp"

namespace flowput::perception {
namespace {

constexpr float kDeg = 3.14159265f / 180.0f;

// The grazing groups' definition (preprocess.cpp, 2b), brute force: the connected components of
// the dropped pixels (above the table, not kept by the disk test) under "8-neighbours closer
// than neighbour_radius"; a component of at least grazing_min_group pixels comes back when one
// of its pixels i has a disk-kept 8-neighbour j closer than grazing_gap whose pixel k = 2j − i
// is disk-kept and the steps k → j, j → i bend by at most grazing_max_bend. Distances in
// preprocess's float expression.
std::vector<char> grazing_definition(const std::vector<char>& above, const std::vector<char>& disk_kept, const std::vector<Eigen::Vector3f>& p,
                                     int w, int h, const PreprocessConfig& cfg) {
  const size_t n = above.size();
  auto d2 = [&](size_t i, size_t j) {
    const float dx = p[j].x() - p[i].x(), dy = p[j].y() - p[i].y(), dz = p[j].z() - p[i].z();
    return dx * dx + dy * dy + dz * dz;
  };
  auto at = [w, h](int x, int y) { return x < 0 || y < 0 || x >= w || y >= h ? -1 : y * w + x; };
  std::vector<int> comp(n, -1);
  std::vector<char> back(n, 0);
  const float r2 = cfg.neighbour_radius * cfg.neighbour_radius, g2 = cfg.grazing_gap * cfg.grazing_gap;
  const float cb = std::cos(cfg.grazing_max_bend);
  int next = 0;
  for (size_t s = 0; s < n; ++s) {
    if (!above[s] || disk_kept[s] || comp[s] >= 0) continue;
    std::vector<size_t> members{s};
    comp[s] = next;
    bool attached = false;
    for (size_t q = 0; q < members.size(); ++q) {
      const size_t i = members[q];
      const int x = static_cast<int>(i) % w, y = static_cast<int>(i) / w;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int jj = (dx == 0 && dy == 0) ? -1 : at(x + dx, y + dy);
          if (jj < 0) continue;
          const size_t j = static_cast<size_t>(jj);
          if (above[j] && !disk_kept[j] && comp[j] < 0 && d2(i, j) < r2) comp[j] = next, members.push_back(j);
          const int kk = at(x + 2 * dx, y + 2 * dy);
          if (!disk_kept[j] || kk < 0 || !disk_kept[static_cast<size_t>(kk)] || !(d2(i, j) < g2)) continue;
          const Eigen::Vector3f a = p[i] - p[j], b = p[j] - p[static_cast<size_t>(kk)];
          const float dot = a.x() * b.x() + a.y() * b.y() + a.z() * b.z();
          attached = attached || (dot > 0 && dot * dot >= cb * cb * (a.x() * a.x() + a.y() * a.y() + a.z() * a.z()) *
                                                            (b.x() * b.x() + b.y() * b.y() + b.z() * b.z()));
        }
    }
    ++next;
    if (attached && members.size() >= static_cast<size_t>(cfg.grazing_min_group))
      for (const size_t i : members) back[i] = 1;
  }
  return back;
}

// A steep finger touching the table, seen along its axis: the hand from `side` touching at
// (x, y) with the finger `deg` below the horizontal heading away from the view's centre.
sim::Scenario steep_finger(const std::string& side, float x, float y, float deg, bool noise, std::uint64_t seed) {
  const Eigen::Vector2f heading = Eigen::Vector2f(x, y).normalized();
  std::string yaml = "frames: 60\nseed: " + std::to_string(seed) + "\n";
  if (!noise) yaml += "camera: {noise: {enabled: false}}\n";
  yaml += "hands:\n  - name: h\n    side: " + side + "\n    shape: finger\n    touches:\n";
  yaml += "      - {target: table, top: [" + std::to_string(x) + ", " + std::to_string(y) + "], start: 1.0, dwell: 0.6, approach: [" +
          std::to_string(heading.x() * std::cos(deg * kDeg)) + ", " + std::to_string(heading.y() * std::cos(deg * kDeg)) + ", " +
          std::to_string(-std::sin(deg * kDeg)) + "]}\n";
  return sim::parse_scenario(yaml, "steep_finger.yaml");
}

// Preprocess's kept pixels against the definition: the disk test's (grazing off; that one is
// checked against its own definition in preprocess_test.cpp) plus grazing_definition, exactly,
// in both code paths, on the cluttered table and on steep fingers (where groups come back).
TEST(PreprocessGrazing, GroupsMatchTheirDefinition) {
  int brought_back = 0;
  for (int scene = 0; scene < 3; ++scene) {
    const sim::Scenario sc = scene == 0 ? sim::load_scenario(sim::resolve_scenario("cluttered_table"))
                                        : steep_finger(scene == 1 ? "south" : "east", scene == 1 ? 0.03f : -0.22f, scene == 1 ? 0.2f : 0.02f, 68, true, 3);
    const sim::Simulator sim(sc);
    const auto rays = pixel_rays(sim.depth_camera());
    for (const int frame : {5, 33}) {
      SCOPED_TRACE("scene " + std::to_string(scene) + ", frame " + std::to_string(frame));
      const BopFrame f = sim.frame(frame);
      const Pose T = f.T_camera_world.inverse();
      const int w = f.depth.width, h = f.depth.height;
      const size_t n = f.depth.size();
      PreprocessConfig cfg, off;
      cfg.grazing_min_group = 2;  // on (off by default)
      off.grazing_min_group = 0;
      const auto [above, p] = brute_heights(f.depth, rays, T, cfg.height_threshold);
      std::vector<char> disk_kept(n, 0);
      const PreprocessResult without = preprocess(f.depth, rays, T, off);
      for (size_t q = 0; q < without.above_pixels.size(); ++q) {
        const size_t i = static_cast<size_t>(without.above_pixels[q]);
        disk_kept[i] = 1;
        ASSERT_EQ(without.above_points_table[q], p[i]) << "pixel " << i;  // the same bits as preprocess's points
      }
      const std::vector<char> back = grazing_definition(above, disk_kept, p, w, h, cfg);
      int n_back = 0;
      for (const char b : back) n_back += b;
      brought_back += n_back;
      for (const bool avx2 : {true, false}) {
        SCOPED_TRACE(avx2 ? "AVX2 allowed" : "baseline");
        PreprocessScratch scratch;
        scratch.avx2 = avx2;
        const PreprocessResult r = preprocess(f.depth, rays, T, cfg, scratch);
        std::vector<char> kept(n, 0);
        for (const int i : r.above_pixels) kept[static_cast<size_t>(i)] = 1;
        size_t wrong = 0;
        for (size_t i = 0; i < n; ++i) wrong += kept[i] != (disk_kept[i] || back[i]);
        EXPECT_EQ(wrong, 0u);
        EXPECT_EQ(r.removed_isolated, without.removed_isolated - n_back);
        EXPECT_TRUE(std::is_sorted(r.above_pixels.begin(), r.above_pixels.end()));
      }
    }
  }
  std::cout << brought_back << " pixels brought back by grazing groups\n";
  EXPECT_GT(brought_back, 20);  // the steep fingers' scenes have groups to bring back
}

// The steep fingers (docs/TOUCH.md, "Random touch benchmark"): a finger 65–70° down,
// seen along its axis (the view ray within ≈ 20° of the finger), from all four table edges,
// with the default noise. Ground truth: the simulator's hand pixels within 2 cm of its
// fingertip. The disk test alone drops most of them (one pixel row along the finger is 7 mm of
// depth or more), and the body then ends at the last joint, 12–25 mm up: above touch's 13 mm
// start threshold in most frames.
TEST(PreprocessGrazing, ASteepFingerSeenAlongItsAxisKeepsItsLastPhalanx) {
  struct Place { const char* side; float x, y; };
  const Place places[] = {{"south", 0.03f, 0.2f}, {"north", -0.04f, -0.24f}, {"east", -0.22f, 0.03f}, {"west", 0.22f, -0.02f}};
  int tip = 0, kept_on = 0, kept_off = 0, frames = 0, low_on = 0, low_off = 0;
  std::uint64_t seed = 11;
  for (const Place& pl : places)
    for (const float deg : {65.0f, 70.0f}) {
      const sim::Scenario sc = steep_finger(pl.side, pl.x, pl.y, deg, true, ++seed);
      const sim::Simulator sim(sc);
      const auto rays = pixel_rays(sim.depth_camera());
      const Pose T = sim.T_table_camera();
      for (int fi = 32; fi < 48; fi += 2) {  // in contact: 1.0–1.6 s
        const BopFrame f = sim.frame(fi);
        const sim::SceneState st = sim.state_at(f.timestamp_s);
        ASSERT_TRUE(st.hands[0]);
        const Eigen::Vector3f fingertip = st.hands[0]->fingertip;
        ++frames;
        for (const bool on : {true, false}) {
          PreprocessConfig cfg;
          cfg.grazing_min_group = on ? 2 : 0;
          const PreprocessResult r = preprocess(f.depth, rays, T, cfg);
          std::vector<char> body(f.depth.size(), 0);
          std::vector<float> heights;  // the body's points within 3 cm of the fingertip in plan
          for (const Cluster& c : r.clusters) {
            if (!c.touches_border) continue;
            for (size_t q = 0; q < c.pixels.size(); ++q) {
              body[static_cast<size_t>(c.pixels[q])] = 1;
              if ((c.points_table[q] - fingertip).head<2>().norm() < 0.03f) heights.push_back(c.points_table[q].z());
            }
          }
          std::sort(heights.begin(), heights.end());
          // touch's clearance is the 3rd lowest; 13 mm its start threshold at this range (TOUCH.md)
          const bool low = heights.size() >= 3 && heights[2] <= 0.013f;
          (on ? low_on : low_off) += low;
          for (size_t i = 0; i < f.depth.size(); ++i) {
            if (!f.hand_mask.data[i] || !(f.depth.data[i] > 0)) continue;
            if ((T * (rays[i] * f.depth.data[i]) - fingertip).norm() > 0.02f) continue;
            tip += on;
            (on ? kept_on : kept_off) += body[i];
          }
        }
      }
    }
  std::cout << "fingertip pixels in the body: " << kept_on << " of " << tip << " (disk test alone " << kept_off << "); frames with the 3rd lowest "
            << "point at most 13 mm up: " << low_on << " of " << frames << " (alone " << low_off << ")\n";
  ASSERT_GT(tip, 300);
  // Measured: 115 of 374 pixels (the disk test alone 24); the 3rd lowest point at most 13 mm up
  // in 5 of 64 frames (alone 0). The stage keeps the phalanx's pixels; what it keeps still
  // seldom reaches the start threshold (docs/PERCEPTION.md: off by default).
  EXPECT_GT(kept_on, tip / 4);
  EXPECT_GT(kept_on, 3 * kept_off);
  EXPECT_GT(low_on, low_off);
}

// Flying pixels are still removed. A synthetic frame (camera straight down, 1 m, 1.55 mm a
// pixel): a 6 × 6 × 3 cm block and a 16 mm bar 12 mm above the table running to the border (a
// hovering finger); 30 % of the pixels on their silhouettes mixed between foreground and table
// (uniform, as the simulator's flying pixels), and a scatter of single pixels 5–60 mm above the
// table over 0.5 % of the image. Ground truth: which pixels were made flying. The grazing
// groups bring few of them back (the surfaces are seen face-on: a flying pixel's step along
// the view ray bends 90° from the surface's own steps; a pair mixed alike off a steep flank
// comes back), and almost no scatter pixel over the table is kept.
TEST(PreprocessGrazing, FlyingPixelsAndAScatterAreStillRemoved) {
  const CameraModel cam = CameraModel::from_fov(400, 320, 0.6);
  const auto rays = pixel_rays(cam);
  Pose T_table_camera = Pose::Identity();
  T_table_camera.linear() = Eigen::Vector3f(1, -1, -1).asDiagonal();
  T_table_camera.translation() = Eigen::Vector3f(0, 0, 1);
  const int w = cam.width, h = cam.height;
  std::vector<float> fg(static_cast<size_t>(w) * h, 0.0f);  // the clean height per pixel
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const Eigen::Vector3f p = rays[static_cast<size_t>(y) * w + x];  // at z = 1: metres on the table
      float& v = fg[static_cast<size_t>(y) * w + x];
      if (std::abs(p.x()) < 0.03f && std::abs(p.y()) < 0.03f) v = 0.03f;
      if (p.y() > 0.06f && std::abs(p.x() - 0.05f) < 0.008f) v = 0.012f;
    }
  std::uint32_t state = 5;
  auto rnd = [&state] {  // 0..1
    state = state * 1664525u + 1013904223u;
    return static_cast<float>(state >> 8) / 16777216.0f;
  };
  int flying_total = 0, scatter_total = 0, flying_on = 0, flying_off = 0, scatter_on = 0;
  for (int trial = 0; trial < 4; ++trial) {
    DepthImage depth(w, h, 1.0f);
    std::vector<char> flying(depth.size(), 0), scatter(depth.size(), 0);
    for (int y = 1; y + 1 < h; ++y)
      for (int x = 1; x + 1 < w; ++x) {
        const size_t i = static_cast<size_t>(y) * w + x;
        float lo = fg[i], hi = fg[i];
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            lo = std::min(lo, fg[static_cast<size_t>(y + dy) * w + x + dx]);
            hi = std::max(hi, fg[static_cast<size_t>(y + dy) * w + x + dx]);
          }
        float height = fg[i];
        if (hi - lo > 0.01f && rnd() < 0.3f) {  // a silhouette pixel (the simulator's 1 cm edge)
          height = lo + rnd() * (hi - lo);
          flying[i] = 1;
        } else if (hi == 0.0f && rnd() < 0.005f) {
          height = 0.005f + 0.055f * rnd();
          scatter[i] = 1;
        }
        depth.data[i] = 1.0f - height;
      }
    PreprocessConfig on, off;
    on.grazing_min_group = 2;
    off.grazing_min_group = 0;
    const PreprocessResult on_r = preprocess(depth, rays, T_table_camera, on);
    const PreprocessResult off_r = preprocess(depth, rays, T_table_camera, off);
    for (const int i : on_r.above_pixels) flying_on += flying[static_cast<size_t>(i)], scatter_on += scatter[static_cast<size_t>(i)];
    for (const int i : off_r.above_pixels) flying_off += flying[static_cast<size_t>(i)];
    for (size_t i = 0; i < depth.size(); ++i) flying_total += flying[i], scatter_total += scatter[i];
  }
  std::cout << "flying pixels kept: " << flying_on << " of " << flying_total << " (disk test alone " << flying_off << "); scatter kept "
            << scatter_on << " of " << scatter_total << "\n";
  ASSERT_GT(flying_total, 400);
  ASSERT_GT(scatter_total, 1000);
  // Measured: 509 of 973 flying pixels kept (the disk test alone 491: those mixed within
  // 7.5 mm of the foreground), scatter 4 of 2432. The groups bring back under 3 % of the flying
  // pixels (pairs mixed alike hanging off the bar's steep flank), and no scatter to speak of.
  EXPECT_LE(flying_on - flying_off, flying_total * 3 / 100);
  EXPECT_LE(scatter_on, scatter_total / 200);
}

}  // namespace
}  // namespace flowput::perception
