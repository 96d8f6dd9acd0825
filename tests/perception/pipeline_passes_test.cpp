// The pipeline's smaller passes:
// the shortcuts they take give what the plain computation gives.
//   - preprocess with PreprocessScratch::fixed_rays: the same bits as a fresh scratch, and other
//     rays handed to the same scratch are still seen (its copy refreshed);
//   - RowCursor: the column and row of every pixel, in any order, as % and / give them;
//   - PosedBoxTest::farther_than and the claim without_loose_body_points rests on: a point
//     farther than max(tolerance, kTangentPlaneReach) from a model's box has a surface distance
//     above the tolerance (every tracking sample lies inside the box).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <random>
#include <vector>

#include "core/depth_cloud.hpp"
#include "perception/object_model.hpp"
#include "perception/preprocess.hpp"
#include "perception/scene_pixels.hpp"
#include "perception/surface_distance.hpp"
#include "sim/simulator.hpp"

namespace flowput::perception {
namespace {

struct SimCase {
  sim::Simulator sim{sim::load_scenario(sim::resolve_scenario("cluttered_table"))};
  std::vector<Eigen::Vector3f> rays = pixel_rays(sim.depth_camera());
};
SimCase& cluttered() {
  static SimCase c;
  return c;
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

// Every per-point output and every cluster, bit for bit.
void expect_same(const PreprocessResult& a, const PreprocessResult& b, const char* what) {
  SCOPED_TRACE(what);
  EXPECT_TRUE(same_bits(a.above_pixels, b.above_pixels));
  EXPECT_TRUE(same_bits(a.above_points_table, b.above_points_table));
  EXPECT_TRUE(same_bits(a.above_cluster, b.above_cluster));
  EXPECT_EQ(a.table_pixels, b.table_pixels);
  EXPECT_EQ(a.removed_isolated, b.removed_isolated);
  EXPECT_EQ(a.removed_small, b.removed_small);
  ASSERT_EQ(a.clusters.size(), b.clusters.size());
  for (size_t k = 0; k < a.clusters.size(); ++k) {
    EXPECT_TRUE(same_bits(a.clusters[k].pixels, b.clusters[k].pixels)) << "cluster " << k;
    EXPECT_TRUE(same_bits(a.clusters[k].points_table, b.clusters[k].points_table)) << "cluster " << k;
    EXPECT_EQ(a.clusters[k].touches_border, b.clusters[k].touches_border) << "cluster " << k;
  }
}

TEST(PreprocessFixedRays, SkippingTheComparisonGivesTheSameBitsAndOtherRaysAreStillSeen) {
  SimCase& c = cluttered();
  const BopFrame f0 = c.sim.frame(0), f1 = c.sim.frame(5);
  const Pose T0 = f0.T_camera_world.inverse(), T1 = f1.T_camera_world.inverse();
  const std::vector<Eigen::Vector3f>& rays = c.rays;
  // Other rays (a 2 % longer focal length): other points, so stale cached rays would show.
  std::vector<Eigen::Vector3f> other = rays;
  for (auto& r : other) r.head<2>() *= 0.98f;
  PreprocessConfig cfg;
  cfg.images = false;

  PreprocessScratch scratch;
  scratch.fixed_rays = &rays;
  // First call: nothing cached, the copy is made.
  expect_same(preprocess(f0.depth, rays, T0, cfg, scratch), preprocess(f0.depth, rays, T0, cfg), "first frame");
  EXPECT_EQ(scratch.rays_source, &rays);
  // The comparison skipped (the same vector, its copy made from it).
  const PreprocessResult fixed = preprocess(f1.depth, rays, T1, cfg, scratch);
  expect_same(fixed, preprocess(f1.depth, rays, T1, cfg), "second frame, comparison skipped");
  // Another vector through the same scratch: compared, and its rays used.
  const PreprocessResult with_other = preprocess(f1.depth, other, T1, cfg, scratch);
  expect_same(with_other, preprocess(f1.depth, other, T1, cfg), "other rays");
  EXPECT_FALSE(same_bits(with_other.above_points_table, fixed.above_points_table)) << "the other rays must give other points";
  EXPECT_EQ(scratch.rays_source, &other);
  // Back to the fixed vector: its copy was last made from the other one, so it is compared again.
  expect_same(preprocess(f1.depth, rays, T1, cfg, scratch), fixed, "fixed rays again after other ones");
  EXPECT_EQ(scratch.rays_source, &rays);
}

TEST(RowCursor, GivesEveryPixelsColumnAndRowInAnyOrder) {
  std::mt19937 rng(7);
  for (const int w : {1, 2, 37, 512}) {
    const int h = 23;
    std::vector<int> pixels;
    std::bernoulli_distribution keep(0.3);
    for (int p = 0; p < w * h; ++p)
      if (keep(rng)) pixels.push_back(p);
    std::vector<int> shuffled = pixels;
    std::shuffle(shuffled.begin(), shuffled.end(), rng);
    for (const std::vector<int>* order : {&pixels, &shuffled}) {
      RowCursor at(w);
      for (const int p : *order) {
        int x = -1, y = -1;
        at.locate(p, x, y);
        ASSERT_EQ(x, p % w) << "w " << w << " pixel " << p;
        ASSERT_EQ(y, p / w) << "w " << w << " pixel " << p;
      }
    }
  }
}

TEST(PosedBoxTest, FartherThanIsTheDistanceToTheBoxItself) {
  Aabb b;
  b.extend(Eigen::Vector3f(-0.02f, -0.01f, 0.0f));
  b.extend(Eigen::Vector3f(0.03f, 0.01f, 0.04f));
  const PosedBoxTest box(b, Pose::Identity(), 0.02f);  // the margin does not enter farther_than
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.06f, 0.08f);
  int near = 0, far = 0;
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3f q(u(rng), u(rng), u(rng));
    // Brute force in double: the distance to the nearest point of the box.
    const Eigen::Vector3d qd = q.cast<double>();
    const Eigen::Vector3d nearest = qd.cwiseMax(b.min.cast<double>()).cwiseMin(b.max.cast<double>());
    const double d = (qd - nearest).norm();
    const float r = 0.01f;
    if (std::abs(d - r) < 1e-6) continue;  // float rounding decides there
    EXPECT_EQ(box.farther_than(q, r), d > r) << q.transpose();
    (d > r ? far : near) += 1;
  }
  EXPECT_GT(near, 1000);
  EXPECT_GT(far, 1000);
}

// without_loose_body_points leaves out, without a nearest_fast look-up, the body points farther
// than max(tolerance, kTangentPlaneReach) + 0.1 mm from the model's box. That is right when every
// tracking sample lies in the box (then such a point is farther than kTangentPlaneReach from
// every sample, and its surface distance is the point-to-point one, above the tolerance): checked
// here on every model of cluttered_table, against nearest_fast and the exact nearest().
TEST(PosedBoxTest, APointFarFromAModelsBoxIsFarFromItsSurface) {
  SimCase& c = cluttered();
  std::mt19937 rng(11);
  for (size_t m = 0; m < c.sim.object_models().size(); ++m) {
    const ObjectModel model(c.sim.scenario().objects[m].name, c.sim.object_models()[m]);
    const Aabb& b = model.bounds();
    SCOPED_TRACE(model.name());
    // Every sample inside the bounds, to 1e-5 m (a tenth of the 0.1 mm slack the pipeline adds).
    for (const auto& p : model.tracking().points)
      ASSERT_TRUE((p.array() >= b.min.array() - 1e-5f).all() && (p.array() <= b.max.array() + 1e-5f).all()) << p.transpose();
    const PosedBoxTest box(b, Pose::Identity(), 0.02f);
    std::uniform_real_distribution<float> ux(b.min.x() - 0.03f, b.max.x() + 0.03f), uy(b.min.y() - 0.03f, b.max.y() + 0.03f),
        uz(b.min.z() - 0.03f, b.max.z() + 0.03f);
    for (const float tolerance : {0.0025f, 0.005f, 0.008f}) {
      const float settled = std::max(tolerance, kTangentPlaneReach) + 1e-4f;
      int skipped = 0, looked = 0;
      for (int i = 0; i < 3000; ++i) {
        const Eigen::Vector3f q(ux(rng), uy(rng), uz(rng));
        if (!box.farther_than(q, settled)) {
          ++looked;
          continue;
        }
        ++skipped;
        const NearestResult fast = model.nearest_fast(q), exact = model.nearest(q);
        ASSERT_GE(fast.index, 0);
        EXPECT_GT(surface_distance(model, q, fast), tolerance) << q.transpose();
        EXPECT_GT(exact.distance, std::max(tolerance, kTangentPlaneReach)) << q.transpose();
      }
      EXPECT_GT(skipped, 100) << "tolerance " << tolerance;
      EXPECT_GT(looked, 100) << "tolerance " << tolerance;
    }
  }
}

}  // namespace
}  // namespace flowput::perception
