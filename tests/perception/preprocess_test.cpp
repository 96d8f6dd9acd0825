#include "perception/preprocess.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <unordered_map>

#include "brute_heights.hpp"
#include "core/depth_cloud.hpp"
#include "perception/table_plane.hpp"
#include "sim/simulator.hpp"
#if FLOWPUT_HAVE_PCD
#include "io/pcd_io.hpp"
#include "perception/cloud_frame.hpp"
#include "perception/sensor_scale.hpp"
#endif

namespace flowput::perception {
namespace {

const std::filesystem::path kData = FLOWPUT_SHARED_DATA_DIR;
using sim::kInstanceClutter, sim::kInstanceHand, sim::kInstanceObject, sim::kInstanceOccluder, sim::kInstanceTable;

bool is_object(int id) { return id >= kInstanceObject && id < kInstanceClutter; }
bool is_hand(int id) { return id >= kInstanceHand && id < kInstanceOccluder; }

struct SimCase {
  sim::Simulator sim{sim::load_scenario(sim::resolve_scenario("cluttered_table"))};
  std::vector<Eigen::Vector3f> rays = pixel_rays(sim.depth_camera());
};
SimCase& cluttered() {
  static SimCase c;
  return c;
}

PreprocessResult run(const BopFrame& f, const PreprocessConfig& cfg = {}) {
  return preprocess(f.depth, cluttered().rays, f.T_camera_world.inverse(), cfg);
}

// Two preprocess results are the same, every output bit (the height image's NaNs too).
void expect_same_result(const PreprocessResult& a, const PreprocessResult& b) {
  ASSERT_EQ(a.height.data.size(), b.height.data.size());
  // Not memcmp on empty images (images off): their data() may be null, and memcmp's arguments
  // must not be even for 0 bytes (UBSan's nonnull-attribute finding).
  if (!a.height.data.empty()) {
    EXPECT_EQ(std::memcmp(a.height.data.data(), b.height.data.data(), a.height.data.size() * sizeof(float)), 0);
  }
  EXPECT_EQ(a.labels.data, b.labels.data);
  EXPECT_EQ(a.above_pixels, b.above_pixels);
  EXPECT_EQ(a.above_points_table, b.above_points_table);
  EXPECT_EQ(a.above_cluster, b.above_cluster);
  EXPECT_EQ(a.table_pixels, b.table_pixels);
  EXPECT_EQ(a.removed_isolated, b.removed_isolated);
  EXPECT_EQ(a.removed_small, b.removed_small);
  ASSERT_EQ(a.clusters.size(), b.clusters.size());
  for (size_t k = 0; k < a.clusters.size(); ++k) {
    EXPECT_EQ(a.clusters[k].pixels, b.clusters[k].pixels);
    EXPECT_EQ(a.clusters[k].points_table, b.clusters[k].points_table);
    EXPECT_EQ(a.clusters[k].bounds_table.min, b.clusters[k].bounds_table.min);
    EXPECT_EQ(a.clusters[k].bounds_table.max, b.clusters[k].bounds_table.max);
    EXPECT_EQ(a.clusters[k].touches_border, b.clusters[k].touches_border);
  }
}

// The isolated-point filter's definition, brute force: the pixels above the table within the
// disk of radius r pixels around (x, y) (itself excluded) whose points are closer than √r2, with
// the same float expression as preprocess's distance.
int disk_count(const std::vector<char>& above, const std::vector<Eigen::Vector3f>& p, int w, int h, int x, int y, int r, float r2) {
  const size_t i = static_cast<size_t>(y) * w + x;
  int count = 0;
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx) {
      const int xx = x + dx, yy = y + dy;
      if ((dx == 0 && dy == 0) || dx * dx + dy * dy > r * r || xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
      const size_t j = static_cast<size_t>(yy) * w + xx;
      if (!above[j]) continue;
      const float ex = p[j].x() - p[i].x(), ey = p[j].y() - p[i].y(), ez = p[j].z() - p[i].z();
      count += ex * ex + ey * ey + ez * ez < r2;
    }
  return count;
}

class PreprocessSim : public ::testing::TestWithParam<int> {};

// Ground truth: the simulator's instance image.
TEST_P(PreprocessSim, ClustersMatchTheInstances) {
  const BopFrame f = cluttered().sim.frame(GetParam());
  const PreprocessResult r = run(f);
  const PreprocessConfig cfg;
  const size_t n = f.depth.size();
  ASSERT_EQ(r.labels.size(), n);

  // a) Object pixels clearly above the threshold (5 mm: the noise, σ ≈ 1.3 mm, moves pixels
  // near 2.5 mm across it) end up in a cluster. Misses are flying pixels at the edges and
  // pixels without 5 neighbours on thin or steep parts.
  size_t object_px = 0, object_in = 0;
  for (size_t i = 0; i < n; ++i)
    if (is_object(f.instances.data[i]) && r.height.data[i] > 0.005f) {
      ++object_px;
      object_in += r.labels.data[i] >= 0;
    }
  ASSERT_GT(object_px, 1000u);
  const double recall = double(object_in) / object_px;
  EXPECT_GT(recall, 0.97);

  // b) The table goes: after the isolated-point filter fewer than 0.5 % of the table's pixels
  // are left (the height threshold alone leaves ≈ 5 %).
  size_t table_px = 0, table_above = 0, table_kept = 0;
  std::vector<std::uint8_t> kept(n, 0);
  for (int i : r.above_pixels) kept[i] = 1;
  for (size_t i = 0; i < n; ++i)
    if (f.instances.data[i] == kInstanceTable && f.depth.data[i] > 0) {
      ++table_px;
      table_above += r.height.data[i] > cfg.height_threshold;
      table_kept += kept[i];
    }
  const double table_left = double(table_kept) / table_px;
  EXPECT_LT(table_left, 0.005);

  // c) Purity: every cluster holding an object and no hand is > 95 % that object (flying
  // pixels mixing it with the table count against it).
  double worst_purity = 1;
  for (const Cluster& c : r.clusters) {
    std::map<int, int> count;
    for (int i : c.pixels) ++count[f.instances.data[i]];
    bool has_hand = false, has_object = false;
    int best = 0, best_id = 0;
    for (auto [id, k] : count) {
      has_hand |= is_hand(id);
      has_object |= is_object(id);
      if (k > best) best = k, best_id = id;
    }
    if (has_hand || !has_object) continue;
    const double purity = double(best) / c.pixels.size();
    worst_purity = std::min(worst_purity, purity);
    EXPECT_GT(purity, 0.95) << "cluster dominated by instance " << best_id << ", " << c.pixels.size() << " pixels";
    EXPECT_FALSE(c.touches_border);
  }

  // d) A hand in view: the cluster with most of its pixels touches the image border.
  std::map<int, std::map<int, int>> hand_clusters;  // hand id → cluster → pixels
  for (size_t i = 0; i < n; ++i)
    if (is_hand(f.instances.data[i]) && r.labels.data[i] >= 0) ++hand_clusters[f.instances.data[i]][r.labels.data[i]];
  for (const auto& [id, by_cluster] : hand_clusters) {
    int best = 0, cl = -1, total = 0;
    for (auto [c, k] : by_cluster) {
      total += k;
      if (k > best) best = k, cl = c;
    }
    if (total < 300) continue;  // only a fingertip's worth in view
    EXPECT_TRUE(r.clusters[cl].touches_border) << "hand " << id;
  }
  std::cout << "frame " << GetParam() << ": " << r.clusters.size() << " clusters, object recall " << 100 * recall
            << " %, table above threshold " << 100.0 * table_above / table_px << " % → kept " << 100 * table_left
            << " %, worst purity " << 100 * worst_purity << " %, hands " << hand_clusters.size() << ", ms " << r.time_ms_height
            << " + " << r.time_ms_filter << " + " << r.time_ms_cluster << "\n";
}

INSTANTIATE_TEST_SUITE_P(ClutteredTable, PreprocessSim, ::testing::Values(0, 20, 45));

TEST(Preprocess, PointsInBoxAreTheObjectsNotTheNeighbours) {
  SimCase& c = cluttered();
  const BopFrame f = c.sim.frame(20);
  const sim::SceneState st = c.sim.state_at(f.timestamp_s);
  const PreprocessResult r = run(f);
  // Table-frame point → pixel, to read each returned point's instance (the points are copies).
  auto key = [](const Eigen::Vector3f& p) {
    std::uint32_t b[3];
    std::memcpy(b, p.data(), sizeof b);
    return (std::uint64_t(b[0]) * 0x9E3779B1u) ^ (std::uint64_t(b[1]) << 21) ^ (std::uint64_t(b[2]) << 42) ^ b[2];
  };
  std::unordered_multimap<std::uint64_t, int> pixel_of;
  for (size_t k = 0; k < r.above_pixels.size(); ++k) pixel_of.emplace(key(r.above_points_table[k]), r.above_pixels[k]);

  for (size_t k = 0; k < st.T_table_object.size(); ++k) {
    SCOPED_TRACE("object " + std::to_string(k));
    const int id = kInstanceObject + static_cast<int>(k);
    const Aabb box = c.sim.object_models()[k].bounds();
    const auto pts = points_in_box(r.above_points_table, box, st.T_table_object[k], 0.01f);
    size_t own = 0, other = 0;
    for (const auto& p : pts) {
      const auto range = pixel_of.equal_range(key(p));
      ASSERT_NE(range.first, range.second);
      const int inst = f.instances.data[range.first->second];
      if (inst == id)
        ++own;
      else if (!is_hand(inst))  // a hand touching the object is in its box, rightly
        ++other;
    }
    size_t own_kept = 0;
    for (int i : r.above_pixels) own_kept += f.instances.data[i] == id;
    ASSERT_GT(own_kept, 100u);
    // All of the object's surviving points (its true pose, box + 1 cm), and little else: the
    // rest are flying pixels of the table and its edges.
    EXPECT_GT(double(own) / own_kept, 0.99);
    EXPECT_LT(double(other) / pts.size(), 0.03);
  }
  // An empty box gives nothing.
  EXPECT_TRUE(points_in_box(r.above_points_table, Aabb{}, Pose::Identity(), 0.01f).empty());
}

TEST(Preprocess, EmptyAndMismatchedInput) {
  const PreprocessResult none = preprocess(DepthImage{}, {}, Pose::Identity());
  EXPECT_TRUE(none.clusters.empty());
  EXPECT_THROW(preprocess(DepthImage(4, 4, 1.0f), std::vector<Eigen::Vector3f>(3), Pose::Identity()), std::invalid_argument);
  // All invalid: nothing above the table, all NaN heights.
  const CameraModel cam = CameraModel::from_fov(64, 48, 1.2);
  const PreprocessResult empty = preprocess(DepthImage(64, 48, 0.0f), pixel_rays(cam), Pose::Identity());
  EXPECT_TRUE(empty.clusters.empty());
  EXPECT_TRUE(std::isnan(empty.height.at(10, 10)));
  EXPECT_EQ(empty.table_pixels, 0);
}

// Heights (four pixels at a time with SSE2, the rest one by one), the table count and the
// isolated-point filter (a summed-area-table bound, then the window) against a brute force over
// every pair of pixels. The image is 37 × 23 (not a multiple of four pixels), the camera tilted,
// and the depth has holes of every kind (0, NaN, ∞, negative), a block, random spikes and
// table noise across the threshold.
TEST(Preprocess, HeightsAndIsolatedFilterMatchABruteForce) {
  const CameraModel cam = CameraModel::from_fov(37, 23, 0.5);  // ≈ 14 mm a pixel at 1 m: radius 1–2 px
  const auto rays = pixel_rays(cam);
  Pose T_table_camera = Pose::Identity();
  T_table_camera.linear() = (Eigen::AngleAxisf(3.0f, Eigen::Vector3f::UnitX()) * Eigen::AngleAxisf(0.1f, Eigen::Vector3f::UnitY())).toRotationMatrix();
  T_table_camera.translation() = Eigen::Vector3f(0.01f, -0.02f, 1.0f);
  const Eigen::Vector3f up = T_table_camera.linear().row(2).transpose();
  DepthImage depth(cam.width, cam.height, 0.0f);
  std::uint32_t seed = 7;
  auto rnd = [&seed] {  // 0..1
    seed = seed * 1664525u + 1013904223u;
    return static_cast<float>(seed >> 8) / 16777216.0f;
  };
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const Eigen::Vector3f ray = rays[static_cast<size_t>(y) * cam.width + x];
      float h = (rnd() - 0.5f) * 0.008f;                      // table noise across the 2.5 mm threshold
      if (x > 10 && x < 20 && y > 5 && y < 15) h = 0.03f;  // a block
      if (rnd() < 0.03f) h = 0.02f + 0.05f * rnd();          // spikes
      // Depth along the ray to the height h above the table: h = z up·ray + up0.
      depth.at(x, y) = (h - T_table_camera.translation().z()) / up.dot(ray);
      const float u = rnd();
      if (u < 0.02f) depth.at(x, y) = 0.0f;
      else if (u < 0.04f) depth.at(x, y) = std::numeric_limits<float>::quiet_NaN();
      else if (u < 0.05f) depth.at(x, y) = std::numeric_limits<float>::infinity();
      else if (u < 0.06f) depth.at(x, y) = -0.5f;
    }
  PreprocessConfig cfg;
  cfg.grazing_min_group = 0;  // the disk's test alone (the grazing groups: preprocess_grazing_test.cpp)
  cfg.neighbour_radius = 0.02f;  // 1–2 pixels here
  cfg.min_neighbours = 3;
  PreprocessScratch scratch;
  for (int run = 0; run < 2; ++run) {  // the second run reuses the scratch buffers
    const PreprocessResult r = preprocess(depth, rays, T_table_camera, cfg, scratch);
    const size_t n = depth.size();
    std::vector<Eigen::Vector3f> p(n);
    std::vector<char> above(n, 0);
    int table = 0;
    for (size_t i = 0; i < n; ++i) {
      const float z = depth.data[i];
      const bool valid = z > 0 && std::isfinite(z);
      if (!valid) {
        EXPECT_TRUE(std::isnan(r.height.data[i])) << i;
        continue;
      }
      p[i] = T_table_camera * (z * rays[i]);
      // Rounding: the pass computes z (up·ray) + up0 in floats, the reference a transform.
      EXPECT_NEAR(r.height.data[i], p[i].z(), 1e-5f) << i;
      above[i] = r.height.data[i] > cfg.height_threshold;
      table += !above[i];
    }
    EXPECT_EQ(r.table_pixels, table);
    std::vector<char> kept(n, 0);
    for (const int i : r.above_pixels) kept[static_cast<size_t>(i)] = 1;
    int removed = 0, above_count = 0;
    for (size_t i = 0; i < n; ++i) {
      if (!above[i]) {
        EXPECT_FALSE(kept[i]) << i;
        continue;
      }
      ++above_count;
      int nb = 0;
      for (size_t j = 0; j < n; ++j)
        nb += j != i && above[j] && (p[j] - p[i]).squaredNorm() < cfg.neighbour_radius * cfg.neighbour_radius;
      EXPECT_EQ(static_cast<bool>(kept[i]), nb >= cfg.min_neighbours) << "pixel " << i << ": " << nb << " neighbours";
      removed += nb < cfg.min_neighbours;
    }
    EXPECT_GT(above_count, 50);
    EXPECT_GT(removed, 5);  // the spikes: the bound or the window must drop them
    EXPECT_EQ(r.removed_isolated, removed);
  }
}

// A synthetic scene with known answers: a flat table 1 m away, a 6 × 6 cm block 3 cm high in
// the middle, a second block 1.5 cm from it (merged at the 2 cm tolerance, separate at 1 cm),
// one lone spike (isolated), and a bar running to the image border (a body).
TEST(Preprocess, SyntheticBlocksSpikeAndBorder) {
  const CameraModel cam = CameraModel::from_fov(400, 320, 0.6);  // 1.55 mm a pixel at 1 m
  const auto rays = pixel_rays(cam);
  DepthImage depth(cam.width, cam.height, 1.0f);  // camera straight down, table at 1 m
  Pose T_table_camera = Pose::Identity();
  T_table_camera.linear() = Eigen::Vector3f(1, -1, -1).asDiagonal();
  T_table_camera.translation() = Eigen::Vector3f(0, 0, 1);
  auto set_height = [&](int x, int y, float h) { depth.at(x, y) = 1.0f - h; };
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const Eigen::Vector3f p = rays[y * cam.width + x];  // at z = 1: metres on the table
      if (std::abs(p.x()) < 0.03f && std::abs(p.y()) < 0.03f) set_height(x, y, 0.03f);
      if (p.x() > 0.045f && p.x() < 0.08f && std::abs(p.y()) < 0.03f) set_height(x, y, 0.03f);
      if (p.y() > 0.2f && std::abs(p.x() + 0.2f) < 0.02f) set_height(x, y, 0.05f);
    }
  set_height(20, 100, 0.02f);
  PreprocessResult r = preprocess(depth, rays, T_table_camera);
  EXPECT_EQ(r.removed_isolated, 1);
  ASSERT_EQ(r.clusters.size(), 2u);
  int body = 0;
  for (const Cluster& c : r.clusters) {
    body += c.touches_border;
    EXPECT_NEAR(c.bounds_table.max.z(), c.touches_border ? 0.05f : 0.03f, 1e-4f);
  }
  EXPECT_EQ(body, 1);
  EXPECT_NEAR(r.height.at(20, 100), 0.02f, 1e-4f);  // its height is kept, its label is not
  EXPECT_EQ(r.labels.at(20, 100), -1);

  PreprocessConfig tight;
  tight.cluster_tolerance = 0.01f;
  r = preprocess(depth, rays, T_table_camera, tight);
  EXPECT_EQ(r.clusters.size(), 3u);
}

// The clusters, recomputed from preprocess's own kept points by the plain definition (header,
// step 3), with breadth-first searches instead of disjoint sets and with none of the shortcuts
// (the components found in the filter's pass, the box tests, skipping components merged
// already):
//   a) components: 8-neighbouring kept pixels closer than connect_distance;
//   b) two components are merged when an edge pixel of one (an 8-neighbour outside it or
//      outside the image) has a pixel of the other closer than cluster_tolerance among the
//      samples of its window (radius: the tolerance projected at its depth with the smallest
//      ray spacing, capped at max_window_px; every max(1, r / 3) pixels);
//   c) clusters under min_cluster_points dropped, the rest numbered in image order; a cluster
//      with a pixel within border_margin_px of the border touches it.
// Everything is compared exactly: both sides compute the same float expressions.
void expect_clusters_match_the_definition(const PreprocessResult& r, const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays,
                                          const Pose& T_table_camera, const PreprocessConfig& cfg) {
  const int w = depth.width, h = depth.height;
  const size_t n = depth.size();
  std::vector<int> slot(n, -1);  // pixel → index into above_pixels
  for (size_t q = 0; q < r.above_pixels.size(); ++q) slot[static_cast<size_t>(r.above_pixels[q])] = static_cast<int>(q);
  // The pixels the grazing groups brought back (kept with them, not without: the groups are
  // checked against their definition in preprocess_grazing_test.cpp) link to kept neighbours
  // within max(connect_distance, grazing_gap).
  std::vector<char> grazing(n, 0);
  if (cfg.grazing_min_group > 0) {
    PreprocessConfig off = cfg;
    off.grazing_min_group = 0;
    for (const int i : r.above_pixels) grazing[static_cast<size_t>(i)] = 1;
    for (const int i : preprocess(depth, rays, T_table_camera, off).above_pixels) grazing[static_cast<size_t>(i)] = 0;
  }
  const float link2 = std::max(cfg.connect_distance * cfg.connect_distance, cfg.grazing_gap * cfg.grazing_gap);
  auto P = [&](size_t i) -> const Eigen::Vector3f& { return r.above_points_table[static_cast<size_t>(slot[i])]; };
  auto d2 = [&](size_t i, size_t j) {  // the same expression as preprocess's
    const Eigen::Vector3f &a = P(i), &b = P(j);
    const float dx = b.x() - a.x(), dy = b.y() - a.y(), dz = b.z() - a.z();
    return dx * dx + dy * dy + dz * dz;
  };
  // a) Components by breadth-first search.
  std::vector<int> comp(n, -1);
  int n_comp = 0;
  const float c2 = cfg.connect_distance * cfg.connect_distance;
  for (const int start : r.above_pixels) {
    if (comp[static_cast<size_t>(start)] >= 0) continue;
    std::vector<int> queue{start};
    comp[static_cast<size_t>(start)] = n_comp;
    for (size_t k = 0; k < queue.size(); ++k) {
      const int i = queue[k], x = i % w, y = i / w;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if ((dx == 0 && dy == 0) || xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
          const size_t j = static_cast<size_t>(yy) * w + xx;
          const float limit = grazing[static_cast<size_t>(i)] || grazing[j] ? link2 : c2;
          if (slot[j] < 0 || comp[j] >= 0 || !(d2(static_cast<size_t>(i), j) < limit)) continue;
          comp[j] = n_comp;
          queue.push_back(static_cast<int>(j));
        }
    }
    ++n_comp;
  }
  // b) The component graph, then its connected components by breadth-first search.
  std::vector<std::vector<int>> links(static_cast<size_t>(n_comp));
  if (cfg.cluster_tolerance > cfg.connect_distance) {
    float spacing = std::numeric_limits<float>::infinity();  // as preprocess: every 8th pixel
    for (int y = 0; y + 1 < h; y += 8)
      for (int x = 0; x + 1 < w; x += 8) {
        const size_t i = static_cast<size_t>(y) * w + x;
        spacing = std::min({spacing, (rays[i + 1] - rays[i]).norm(), (rays[i + w] - rays[i]).norm()});
      }
    const float t2 = cfg.cluster_tolerance * cfg.cluster_tolerance;
    for (const int i : r.above_pixels) {
      const int x = i % w, y = i / w, a = comp[static_cast<size_t>(i)];
      bool edge = false;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx, yy = y + dy;
          edge |= xx < 0 || yy < 0 || xx >= w || yy >= h || comp[static_cast<size_t>(yy) * w + xx] != a;
        }
      if (!edge) continue;
      const float z = depth.data[static_cast<size_t>(i)];
      const int rad = std::clamp(static_cast<int>(std::ceil(cfg.cluster_tolerance / (z * spacing))), 1, cfg.max_window_px);
      const int stride = std::max(1, rad / 3);
      for (int dy = -rad; dy <= rad; dy += stride)
        for (int dx = -rad; dx <= rad; dx += stride) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
          const size_t j = static_cast<size_t>(yy) * w + xx;
          const int b = comp[j];
          if (slot[j] < 0 || b == a) continue;
          if ((P(j) - P(static_cast<size_t>(i))).squaredNorm() < t2) {
            links[static_cast<size_t>(a)].push_back(b);
            links[static_cast<size_t>(b)].push_back(a);
          }
        }
    }
  }
  std::vector<int> group(static_cast<size_t>(n_comp), -1);
  int n_group = 0;
  for (int c = 0; c < n_comp; ++c) {
    if (group[static_cast<size_t>(c)] >= 0) continue;
    std::vector<int> queue{c};
    group[static_cast<size_t>(c)] = n_group;
    for (size_t k = 0; k < queue.size(); ++k)
      for (const int b : links[static_cast<size_t>(queue[k])])
        if (group[static_cast<size_t>(b)] < 0) {
          group[static_cast<size_t>(b)] = n_group;
          queue.push_back(b);
        }
    ++n_group;
  }
  // c) Sizes, numbering in image order, labels.
  std::vector<int> size(static_cast<size_t>(n_group), 0), number(static_cast<size_t>(n_group), -1);
  for (const int i : r.above_pixels) ++size[static_cast<size_t>(group[static_cast<size_t>(comp[static_cast<size_t>(i)])])];
  std::vector<std::vector<int>> pixels;
  std::vector<bool> border;
  int small = 0;
  const int m = cfg.border_margin_px;
  for (const int i : r.above_pixels) {  // in image order
    const int g = group[static_cast<size_t>(comp[static_cast<size_t>(i)])];
    if (size[static_cast<size_t>(g)] < cfg.min_cluster_points) {
      ++small;
      continue;
    }
    if (number[static_cast<size_t>(g)] < 0) {
      number[static_cast<size_t>(g)] = static_cast<int>(pixels.size());
      pixels.emplace_back();
      border.push_back(false);
    }
    const size_t k = static_cast<size_t>(number[static_cast<size_t>(g)]);
    pixels[k].push_back(i);
    const int x = i % w, y = i / w;
    if (x < m || y < m || x >= w - m || y >= h - m) border[k] = true;
  }
  EXPECT_EQ(r.removed_small, small);
  ASSERT_EQ(r.clusters.size(), pixels.size());
  for (size_t k = 0; k < pixels.size(); ++k) {
    const Cluster& c = r.clusters[k];
    EXPECT_EQ(c.pixels, pixels[k]) << "cluster " << k;
    EXPECT_EQ(c.touches_border, border[k]) << "cluster " << k;
    ASSERT_EQ(c.points_table.size(), c.pixels.size());
    Aabb b;
    for (size_t q = 0; q < c.pixels.size(); ++q) {
      EXPECT_EQ(c.points_table[q], P(static_cast<size_t>(c.pixels[q])));
      b.extend(c.points_table[q]);
    }
    EXPECT_EQ(c.bounds_table.min, b.min);
    EXPECT_EQ(c.bounds_table.max, b.max);
  }
  for (size_t i = 0; i < n; ++i) {
    const int g = slot[i] >= 0 ? group[static_cast<size_t>(comp[i])] : -1;
    EXPECT_EQ(r.labels.data[i], g >= 0 ? number[static_cast<size_t>(g)] : -1) << "pixel " << i;
  }
  std::cout << r.above_pixels.size() << " kept pixels: " << n_comp << " components, " << n_group << " groups, "
            << r.clusters.size() << " clusters\n";
}

// Random blocks, bars and spikes on a noisy table seen by a tilted camera, with holes, at
// several tolerances (merging off, 1.5 cm, the default 2 cm, 4 cm).
TEST(Preprocess, ClustersMatchABreadthFirstSearchOnRandomFrames) {
  const CameraModel cam = CameraModel::from_fov(160, 120, 0.9);  // ≈ 6 mm a pixel at 0.9 m
  const auto rays = pixel_rays(cam);
  Pose T_table_camera = Pose::Identity();
  T_table_camera.linear() = (Eigen::AngleAxisf(2.9f, Eigen::Vector3f::UnitX()) * Eigen::AngleAxisf(0.15f, Eigen::Vector3f::UnitY())).toRotationMatrix();
  T_table_camera.translation() = Eigen::Vector3f(0.0f, 0.0f, 0.9f);
  const Eigen::Vector3f up = T_table_camera.linear().row(2).transpose();
  std::uint32_t seed = 11;
  auto rnd = [&seed] {  // 0..1
    seed = seed * 1664525u + 1013904223u;
    return static_cast<float>(seed >> 8) / 16777216.0f;
  };
  PreprocessScratch scratch;
  for (int frame = 0; frame < 6; ++frame) {
    // Blocks of random size and height, some a few pixels apart (merged or not depending on the
    // tolerance), one reaching the border.
    struct Block { int x0, y0, x1, y1; float h; };
    std::vector<Block> blocks;
    for (int b = 0; b < 14; ++b) {
      const int x0 = static_cast<int>(rnd() * cam.width), y0 = static_cast<int>(rnd() * cam.height);
      blocks.push_back({x0, y0, x0 + 3 + static_cast<int>(rnd() * 20), y0 + 3 + static_cast<int>(rnd() * 20), 0.01f + 0.08f * rnd()});
    }
    DepthImage depth(cam.width, cam.height, 0.0f);
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        const Eigen::Vector3f ray = rays[static_cast<size_t>(y) * cam.width + x];
        float ht = (rnd() - 0.5f) * 0.008f;  // table noise across the threshold
        for (const Block& b : blocks)
          if (x >= b.x0 && x < b.x1 && y >= b.y0 && y < b.y1) ht = std::max(ht, b.h + (rnd() - 0.5f) * 0.004f);
        if (rnd() < 0.01f) ht = 0.02f + 0.05f * rnd();  // spikes
        depth.at(x, y) = (ht - T_table_camera.translation().z()) / up.dot(ray);
        const float u = rnd();
        if (u < 0.02f) depth.at(x, y) = 0.0f;
        else if (u < 0.03f) depth.at(x, y) = std::numeric_limits<float>::quiet_NaN();
      }
    for (const float tolerance : {0.0f, 0.015f, 0.02f, 0.04f}) {
      SCOPED_TRACE("frame " + std::to_string(frame) + ", tolerance " + std::to_string(tolerance));
      PreprocessConfig cfg;
      cfg.neighbour_radius = 0.012f;  // 2 pixels
      cfg.connect_distance = 0.01f;
      cfg.cluster_tolerance = tolerance;
      cfg.min_cluster_points = 8;
      const PreprocessResult r = preprocess(depth, rays, T_table_camera, cfg, scratch);
      EXPECT_GT(r.clusters.size(), 3u);
      expect_clusters_match_the_definition(r, depth, rays, T_table_camera, cfg);
    }
    // The scratch keeps up · ray between calls: after a change of the camera's pose or of the
    // rays, the same result as with a new scratch (the heights bit for bit).
    Pose T_moved = T_table_camera;
    T_moved.linear() = Eigen::AngleAxisf(0.05f * (frame + 1), Eigen::Vector3f::UnitX()).toRotationMatrix() * T_table_camera.linear();
    std::vector<Eigen::Vector3f> rays_moved = rays;
    for (auto& ray : rays_moved) ray.x() *= 1.01f;
    for (const bool move_rays : {false, true}) {
      const auto& rs = move_rays ? rays_moved : rays;
      const PreprocessResult kept_scratch = preprocess(depth, rs, T_moved, PreprocessConfig{}, scratch);
      const PreprocessResult fresh = preprocess(depth, rs, T_moved, PreprocessConfig{});
      ASSERT_EQ(kept_scratch.height.size(), fresh.height.size());
      EXPECT_EQ(std::memcmp(kept_scratch.height.data.data(), fresh.height.data.data(), fresh.height.size() * sizeof(float)), 0);
      EXPECT_EQ(kept_scratch.above_pixels, fresh.above_pixels);
      EXPECT_EQ(kept_scratch.labels.data, fresh.labels.data);
    }
  }
}

// The same on simulated frames: objects, clutter and hands on the cluttered table.
TEST(Preprocess, ClustersMatchABreadthFirstSearchOnSimulatedFrames) {
  for (const int frame : {0, 33}) {
    SCOPED_TRACE("frame " + std::to_string(frame));
    const BopFrame f = cluttered().sim.frame(frame);
    const PreprocessResult r = run(f);
    EXPECT_GT(r.clusters.size(), 3u);
    expect_clusters_match_the_definition(r, f.depth, cluttered().rays, f.T_camera_world.inverse(), PreprocessConfig{});
    PreprocessConfig grazing;  // with the grazing groups on: their pixels' links
    grazing.grazing_min_group = 2;
    expect_clusters_match_the_definition(run(f, grazing), f.depth, cluttered().rays, f.T_camera_world.inverse(), grazing);
    // Without the images (as the pipeline runs it): the same points and clusters, and
    // above_cluster is the label image at the kept pixels.
    ASSERT_EQ(r.above_cluster.size(), r.above_pixels.size());
    for (size_t q = 0; q < r.above_pixels.size(); ++q) EXPECT_EQ(r.above_cluster[q], r.labels.data[static_cast<size_t>(r.above_pixels[q])]);
    PreprocessConfig no_images;
    no_images.images = false;
    const PreprocessResult s = run(f, no_images);
    EXPECT_TRUE(s.height.empty());
    EXPECT_TRUE(s.labels.empty());
    EXPECT_EQ(s.above_pixels, r.above_pixels);
    EXPECT_EQ(s.above_points_table, r.above_points_table);
    EXPECT_EQ(s.above_cluster, r.above_cluster);
    ASSERT_EQ(s.clusters.size(), r.clusters.size());
    for (size_t k = 0; k < r.clusters.size(); ++k) {
      EXPECT_EQ(s.clusters[k].pixels, r.clusters[k].pixels);
      EXPECT_EQ(s.clusters[k].touches_border, r.clusters[k].touches_border);
    }
  }
}

// One scratch over frames of different sizes (the full simulated frame, a crop of it with an odd
// width, the full frame again) gives what a new scratch gives: the per-pixel work buffers
// (edge bits, marks, points, the up · ray cache) carry nothing from one call into the next. A
// leftover edge bit would add a neighbour (or a link) that is not there.
TEST(Preprocess, AReusedScratchAcrossImageSizesGivesTheSameResult) {
  const BopFrame f = cluttered().sim.frame(12);
  const Pose T = f.T_camera_world.inverse();
  const int w = f.depth.width, x0 = 37, y0 = 51, cw = 301, ch = 207;
  DepthImage crop(cw, ch, 0.0f);
  std::vector<Eigen::Vector3f> crop_rays(static_cast<size_t>(cw) * ch);
  for (int y = 0; y < ch; ++y)
    for (int x = 0; x < cw; ++x) {
      crop.at(x, y) = f.depth.at(x0 + x, y0 + y);
      crop_rays[static_cast<size_t>(y) * cw + x] = cluttered().rays[static_cast<size_t>(y0 + y) * w + x0 + x];
    }
  PreprocessScratch scratch;
  PreprocessConfig cfg;
  cfg.images = false;
  for (int pass = 0; pass < 3; ++pass) {
    SCOPED_TRACE("pass " + std::to_string(pass));
    const bool full = pass != 1;
    const DepthImage& d = full ? f.depth : crop;
    const auto& rs = full ? cluttered().rays : crop_rays;
    const PreprocessResult reused = preprocess(d, rs, T, cfg, scratch);
    const PreprocessResult fresh = preprocess(d, rs, T, cfg);
    EXPECT_GT(fresh.clusters.size(), 2u);
    expect_same_result(reused, fresh);
  }
}

// The isolated-point filter on simulated frames at the radii the pipeline meets (windows of 3–7
// pixels: the byte-row counts) and at 2 cm (windows past 7 pixels: the plain disk walk), against
// its definition with none of the shortcuts: a pixel above the table is kept when at least
// min_neighbours other pixels above the table lie within neighbour_radius of it in the image
// disk of radius r = ceil(radius / (z · spacing)), clamped to [1, the radius at the nearest
// point]. Exact, no tolerance: the points are computed with preprocess's float expression (and
// checked equal to its output), so every distance compared is the same float as preprocess's.
// Both code paths (AVX2, where the CPU has it, and baseline x86-64).
TEST(Preprocess, IsolatedFilterMatchesTheDiskDefinitionOnSimulatedFrames) {
  const auto& rays = cluttered().rays;
  for (const bool wide : {false, true})
    for (const int frame : {0, 33}) {
      SCOPED_TRACE((wide ? "wide, frame " : "frame ") + std::to_string(frame));
      const BopFrame f = cluttered().sim.frame(frame);
      const Pose T = f.T_camera_world.inverse();
      PreprocessConfig cfg;
      cfg.grazing_min_group = 0;  // the disk's test alone (the grazing groups: preprocess_grazing_test.cpp)
      if (wide) cfg.neighbour_radius = 0.02f, cfg.connect_distance = 0.02f;  // ≈ 8 px at 95 cm
      const int w = f.depth.width, h = f.depth.height;
      const size_t n = f.depth.size();
      const auto [above, p] = brute_heights(f.depth, rays, T, cfg.height_threshold);
      float z_min = std::numeric_limits<float>::infinity();
      for (size_t i = 0; i < n; ++i)
        if (above[i]) z_min = std::min(z_min, f.depth.data[i]);
      float spacing = std::numeric_limits<float>::infinity();  // as preprocess: every 8th pixel
      for (int y = 0; y + 1 < h; y += 8)
        for (int x = 0; x + 1 < w; x += 8) {
          const size_t i = static_cast<size_t>(y) * w + x;
          spacing = std::min({spacing, (rays[i + 1] - rays[i]).norm(), (rays[i + w] - rays[i]).norm()});
        }
      const int max_r = std::clamp(static_cast<int>(std::ceil(cfg.neighbour_radius / (z_min * spacing))), 1, cfg.max_window_px);
      const float r2 = cfg.neighbour_radius * cfg.neighbour_radius;
      std::vector<char> expect_kept(n, 0);
      int expect_removed = 0, windows_past_7 = 0, windows_3_to_7 = 0;
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const size_t i = static_cast<size_t>(y) * w + x;
          if (!above[i]) continue;
          const float rf = (cfg.neighbour_radius / spacing) / f.depth.data[i];
          const int r = std::clamp(static_cast<int>(std::ceil(rf)), 1, max_r);
          windows_past_7 += r > 7;
          windows_3_to_7 += r >= 3 && r <= 7;
          const int count = disk_count(above, p, w, h, x, y, r, r2);
          expect_kept[i] = count >= cfg.min_neighbours;
          expect_removed += !expect_kept[i];
        }
      // Both window paths are exercised: the byte-row counts (3–7 px) and, wider, the plain walk.
      EXPECT_GT(wide ? windows_past_7 : windows_3_to_7, 10000);
      std::cout << (wide ? "wide " : "") << "frame " << frame << ": windows of 3-7 px " << windows_3_to_7 << ", past 7 px " << windows_past_7
                << ", removed " << expect_removed << "\n";
      for (const bool avx2 : {true, false}) {
        SCOPED_TRACE(avx2 ? "AVX2 allowed" : "baseline");
        PreprocessScratch scratch;
        scratch.avx2 = avx2;
        const PreprocessResult r = preprocess(f.depth, rays, T, cfg, scratch);
        std::vector<char> kept(n, 0);
        for (size_t q = 0; q < r.above_pixels.size(); ++q) {
          const size_t i = static_cast<size_t>(r.above_pixels[q]);
          kept[i] = 1;
          ASSERT_EQ(r.above_points_table[q], p[i]) << "pixel " << i;  // the same bits: the distances above are preprocess's
        }
        size_t wrong = 0;
        for (size_t i = 0; i < n; ++i) wrong += kept[i] != expect_kept[i];
        EXPECT_EQ(wrong, 0u);
        EXPECT_EQ(r.removed_isolated, expect_removed);
        EXPECT_GT(r.above_pixels.size(), 15000u);
      }
    }
}

// The disk counts at every window radius from 2 to the cap (12 px): the row masks of c), the
// disk-shaped byte rows of b) (radius ≤ 7) and the AVX2 steps of more than one row chunk (a row
// of a radius past 3 is longer than 8 pixels) against the definition, every offset of the disk
// counted plainly. A table seen from above, 1 m away, ≈ 3.3 mm a pixel; pixels above the
// threshold scattered at a density that puts their neighbour counts around min_neighbours
// (so the decision is close for many pixels: wrong by one pixel of a row's span, or one lane,
// and some pixel flips), their heights spread over half the radius so that some of the disk's
// pixels are farther than the radius in 3D. Exact, no tolerance: the points are checked bit-equal to
// preprocess's and the distance is the same float expression.
TEST(Preprocess, DiskCountsMatchTheDefinitionAtEveryWindowRadius) {
  const CameraModel cam = CameraModel::from_fov(160, 120, 0.5);
  const auto rays = pixel_rays(cam);
  const int w = cam.width, h = cam.height;
  const size_t n = static_cast<size_t>(w) * h;
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisf(3.14159265f, Eigen::Vector3f::UnitX()).toRotationMatrix();  // looking down
  T.translation() = Eigen::Vector3f(0, 0, 1.0f);
  const Eigen::Vector3f up = T.linear().row(2).transpose();
  float spacing = std::numeric_limits<float>::infinity();  // as preprocess: every 8th pixel
  for (int y = 0; y + 1 < h; y += 8)
    for (int x = 0; x + 1 < w; x += 8) {
      const size_t i = static_cast<size_t>(y) * w + x;
      spacing = std::min({spacing, (rays[i + 1] - rays[i]).norm(), (rays[i + w] - rays[i]).norm()});
    }
  std::uint32_t seed = 11;
  auto rnd = [&seed] {  // 0..1
    seed = seed * 1664525u + 1013904223u;
    return static_cast<float>(seed >> 8) / 16777216.0f;
  };
  for (int R = 2; R <= 12; ++R) {
    SCOPED_TRACE("radius " + std::to_string(R) + " px");
    PreprocessConfig cfg;
    cfg.grazing_min_group = 0;  // the disk's test alone (the grazing groups: preprocess_grazing_test.cpp)
    // Just under R pixels at the points' depths (0.97–0.996 m): the disk's rim pixels (the
    // largest |dx| of each row, 2.8–3.6 px away for R = 3, 4) can be within it.
    cfg.neighbour_radius = (static_cast<float>(R) - 0.1f) * spacing * 0.985f;
    cfg.max_window_px = 12;
    const float area = 3.14159265f * static_cast<float>(R * R);
    DepthImage depth(w, h, 0.0f);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        // Blocks of 20 × 20 pixels of one density each, 0.5 to 2.5 × min_neighbours a disk.
        std::uint32_t b = static_cast<std::uint32_t>((y / 20) * 16 + x / 20 + R * 131) * 2654435761u;
        const float density = (0.5f + 2.0f * static_cast<float>(b >> 24) / 255.0f) * static_cast<float>(cfg.min_neighbours) / area;
        float height = 0.0f;  // the table
        if (rnd() < density) height = cfg.height_threshold + 0.001f + rnd() * 0.5f * cfg.neighbour_radius;
        const Eigen::Vector3f ray = rays[static_cast<size_t>(y) * w + x];
        depth.at(x, y) = (height - T.translation().z()) / up.dot(ray);
      }
    std::vector<Eigen::Vector3f> p(n);
    std::vector<char> above(n, 0);
    float z_min = std::numeric_limits<float>::infinity();
    for (size_t i = 0; i < n; ++i) {
      const float z = depth.data[i];
      const Eigen::Vector3f ray = rays[i];
      above[i] = z * (up.x() * ray.x() + up.y() * ray.y() + up.z() * ray.z()) + T.translation().z() > cfg.height_threshold;
      if (!above[i]) continue;
      p[i] = T * (ray * z);
      z_min = std::min(z_min, z);
    }
    const int max_r = std::clamp(static_cast<int>(std::ceil(cfg.neighbour_radius / (z_min * spacing))), 1, cfg.max_window_px);
    const float r2 = cfg.neighbour_radius * cfg.neighbour_radius;
    std::vector<char> expect_kept(n, 0);
    int expect_removed = 0, at_radius = 0, close = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const size_t i = static_cast<size_t>(y) * w + x;
        if (!above[i]) continue;
        const int r = std::clamp(static_cast<int>(std::ceil((cfg.neighbour_radius / spacing) / depth.data[i])), 1, max_r);
        at_radius += r == R;
        const int count = disk_count(above, p, w, h, x, y, r, r2);
        expect_kept[i] = count >= cfg.min_neighbours;
        expect_removed += !expect_kept[i];
        close += std::abs(count - cfg.min_neighbours) <= 1;
      }
    std::cout << "radius " << R << ": at it " << at_radius << ", one from flipping " << close << ", removed " << expect_removed << "\n";
    // The radius is the one meant, and many decisions are one neighbour from flipping.
    EXPECT_GT(at_radius, 200);
    EXPECT_GT(close, 100);
    for (const bool avx2 : {true, false}) {
      SCOPED_TRACE(avx2 ? "AVX2 allowed" : "baseline");
      PreprocessScratch scratch;
      scratch.avx2 = avx2;
      const PreprocessResult r = preprocess(depth, rays, T, cfg, scratch);
      std::vector<char> kept(n, 0);
      for (size_t q = 0; q < r.above_pixels.size(); ++q) {
        const size_t i = static_cast<size_t>(r.above_pixels[q]);
        kept[i] = 1;
        ASSERT_EQ(r.above_points_table[q], p[i]) << "pixel " << i;
      }
      size_t wrong = 0;
      for (size_t i = 0; i < n; ++i) wrong += kept[i] != expect_kept[i];
      EXPECT_EQ(wrong, 0u);
      EXPECT_EQ(r.removed_isolated, expect_removed);
    }
  }
}

// The AVX2 code (32 pixels a pass for the heights; the rest the same source VEX-encoded) and the
// baseline x86-64 code give the same bits: every height, label, kept pixel, point, cluster and
// count, over frames of two scenarios, with the images on and off. On a CPU without AVX2 both
// runs would take the baseline code and compare it with itself, so the test skips there.
TEST(Preprocess, Avx2AndBaselineCodeGiveTheSameBits) {
  if (!__builtin_cpu_supports("avx2")) GTEST_SKIP() << "this CPU has no AVX2: there is no AVX2 code path to compare with the baseline";
  const sim::Simulator toy(sim::load_scenario(sim::resolve_scenario("toy_car")));
  const std::vector<Eigen::Vector3f> toy_rays = pixel_rays(toy.depth_camera());
  for (const bool images : {true, false})
    for (int s = 0; s < 2; ++s)
      for (const int frame : {0, 7, 21}) {
        SCOPED_TRACE(std::string(s ? "toy_car" : "cluttered_table") + " frame " + std::to_string(frame) + (images ? "" : ", no images"));
        const sim::Simulator& sim = s ? toy : cluttered().sim;
        const auto& rays = s ? toy_rays : cluttered().rays;
        const BopFrame f = sim.frame(frame);
        PreprocessConfig cfg;
        cfg.images = images;
        PreprocessScratch fast, base;
        base.avx2 = false;
        const PreprocessResult a = preprocess(f.depth, rays, f.T_camera_world.inverse(), cfg, fast);
        const PreprocessResult b = preprocess(f.depth, rays, f.T_camera_world.inverse(), cfg, base);
        ASSERT_EQ(a.height.data.size(), b.height.data.size());
        expect_same_result(a, b);
        EXPECT_GT(a.above_pixels.size(), 1000u);
      }
}

// A per-pixel table height (table_model.hpp) is subtracted from each pixel's height above the
// plane: the same float subtraction as a reference computed from the plane-only heights, so the
// heights are equal bit for bit, and exactly the pixels whose difference exceeds the threshold
// are above the table (a field of ±3 mm moves thousands of them across it). The AVX2 and
// baseline code agree with a table too; a table of the wrong size is refused.
TEST(Preprocess, SubtractsATableHeightPerPixel) {
  const BopFrame f = cluttered().sim.frame(3);
  const auto& rays = cluttered().rays;
  const Pose T = f.T_camera_world.inverse();
  std::vector<float> table(f.depth.size());
  for (size_t i = 0; i < table.size(); ++i) {
    const float x = static_cast<float>(i % static_cast<size_t>(f.depth.width)), y = static_cast<float>(i / static_cast<size_t>(f.depth.width));
    table[i] = 0.003f * std::sin(x / 37.0f) * std::cos(y / 23.0f);
  }
  PreprocessConfig cfg;
  PreprocessScratch s0, s1, base;
  base.avx2 = false;
  const PreprocessResult plane = preprocess(f.depth, rays, T, cfg, s0);
  const PreprocessResult with = preprocess(f.depth, rays, T, cfg, s1, table);
  int above = 0, moved = 0;
  for (size_t i = 0; i < table.size(); ++i) {
    const float expected = plane.height.data[i] - table[i];
    if (std::isnan(plane.height.data[i])) {
      EXPECT_TRUE(std::isnan(with.height.data[i]));
      continue;
    }
    ASSERT_EQ(std::memcmp(&with.height.data[i], &expected, sizeof(float)), 0) << "pixel " << i;
    above += expected > cfg.height_threshold;
    moved += (expected > cfg.height_threshold) != (plane.height.data[i] > cfg.height_threshold);
  }
  EXPECT_GT(moved, 1000);
  // Every pixel above the table is either kept or dropped as isolated or small.
  size_t in_clusters = 0;
  for (const Cluster& c : with.clusters) in_clusters += c.pixels.size();
  EXPECT_EQ(static_cast<int>(with.above_pixels.size()) + with.removed_isolated, above);
  EXPECT_EQ(in_clusters + static_cast<size_t>(with.removed_small), with.above_pixels.size());
  expect_same_result(with, preprocess(f.depth, rays, T, cfg, base, table));
  const std::vector<float> wrong(table.size() - 1, 0.0f);
  EXPECT_THROW(preprocess(f.depth, rays, T, cfg, s1, wrong), std::invalid_argument);
}

#if FLOWPUT_HAVE_PCD
// Per labelled object of a real scene (labels 20-29 object 1, 30-39 object 2, ...: label / 10):
// the cluster holding most of its points above the height threshold; recall = that share of the
// object's points, precision = the object's share of that cluster; means over the objects of at
// least 100 valid points. The definitions of bench/perception_real/mosd_bench.cpp, so that the
// figures are the benchmark's.
struct MosdScore {
  double precision = 0, recall = 0;
  int objects = 0;
};
MosdScore mosd_score(const PointSet& cloud, const CloudFrame& frame, const PreprocessResult& r, const PreprocessConfig& cfg) {
  std::map<int, std::map<int, int>> by_object;  // object → cluster → points above the threshold
  std::map<int, int> object_all, cluster_size;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const int l = static_cast<int>(cloud.labels[i]), c = r.labels.data[i];
    if (c >= 0) ++cluster_size[c];
    if (l < 20 || !(frame.depth.data[i] > 0)) continue;
    ++object_all[l / 10];
    if (r.height.data[i] > cfg.height_threshold) ++by_object[l / 10][c];
  }
  MosdScore s;
  for (const auto& [o, m] : by_object) {
    if (object_all[o] < 100) continue;  // slivers
    int total = 0, best = 0, best_c = -1;
    for (const auto& [c, k] : m) {
      total += k;
      if (c >= 0 && k > best) best = k, best_c = c;
    }
    ++s.objects;
    s.recall += total ? double(best) / total : 0;
    s.precision += best_c >= 0 ? double(best) / cluster_size[best_c] : 0;
  }
  if (s.objects) s.precision /= s.objects, s.recall /= s.objects;
  return s;
}

// Real Kinect v1 scenes (mOSD): plane removal and clustering scored against the labels, with the
// paper's defaults and with the thresholds scaled from the Kinect v1 noise model. Each scene must
// reach docs/BENCHMARKS.md's per-scene precision and recall ("Perception on real captures") less
// 3 percentage points: the pipeline is deterministic (seeded RANSAC, the AVX2 and baseline code
// give the same bits), so the margin only covers the benchmark's rounding to whole percents and
// a compiler's float contractions; a lower figure is a regression. Merging all objects into one
// cluster fails test2 (98 % scaled) and every scene of two or more objects.
TEST(Preprocess, RealScenesClustersAgreeWithTheLabels) {
  const auto dir = kData / "mosd";
  if (!std::filesystem::exists(dir)) GTEST_SKIP() << dir << " absent: shared/data absent";
  struct Expected {
    const char* scene;
    double p_default, r_default, p_scaled, r_scaled;  // percent, from the benchmark
  };
  const Expected expected[] = {{"test2", 46, 100, 98, 100}, {"test18", 46, 100, 48, 100}, {"test26", 42, 82, 46, 82},
                               {"test35", 47, 100, 49, 100}, {"test45", 41, 100, 42, 100}, {"test50", 14, 100, 14, 100},
                               {"test63", 57, 95, 58, 95}};
  constexpr double kMargin = 3;  // percentage points
  for (const Expected& e : expected) {
    SCOPED_TRACE(e.scene);
    const PointSet cloud = load_pcd((dir / (std::string(e.scene) + ".pcd")).string());
    ASSERT_TRUE(cloud.organized());
    const CloudFrame frame = frame_from_cloud(cloud);
    const TablePlaneFit plane = fit_table_plane(valid_points(frame));
    ASSERT_TRUE(plane.ok) << plane.reason;
    SensorScale sc;
    sc.depth_m = frame.median_depth;
    sc.pixel_m = frame.pixel_at_median_depth;
    sc.noise_sigma_m = kinect_v1_sigma(frame.median_depth);
    const PreprocessConfig def, scaled = scaled_preprocess_config(sc);
    const Pose T_table_camera = plane.T_camera_table.inverse();
    const MosdScore d = mosd_score(cloud, frame, preprocess(frame.depth, frame.rays, T_table_camera, def), def);
    const MosdScore s = mosd_score(cloud, frame, preprocess(frame.depth, frame.rays, T_table_camera, scaled), scaled);
    std::cout << e.scene << ": " << d.objects << " objects; defaults P " << 100 * d.precision << " % R " << 100 * d.recall
              << " %; noise-scaled P " << 100 * s.precision << " % R " << 100 * s.recall << " %\n";
    ASSERT_GT(d.objects, 0);
    EXPECT_GE(100 * d.precision, e.p_default - kMargin);
    EXPECT_GE(100 * d.recall, e.r_default - kMargin);
    EXPECT_GE(100 * s.precision, e.p_scaled - kMargin);
    EXPECT_GE(100 * s.recall, e.r_scaled - kMargin);
  }
}
#endif

}  // namespace
}  // namespace flowput::perception
