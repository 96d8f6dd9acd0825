#include "perception/object_model.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <vector>

#include "sim/random.hpp"
#include "sim/shapes.hpp"

namespace flowput::perception {
namespace {

TEST(ObjectModel, CloudsAtTheirSpacingAndNearestMatchesBruteForce) {
  ObjectModel m("car", sim::toy_car());
  EXPECT_EQ(m.name(), "car");
  // Sample counts scale with 1/spacing²: the 2 mm cloud has about 25× the 1 cm cloud's points.
  const double ratio = static_cast<double>(m.tracking().size()) / m.fitness().size();
  EXPECT_GT(ratio, 15);
  EXPECT_LT(ratio, 35);
  EXPECT_TRUE(m.tracking().has_normals());
  ObjectModel moved = std::move(m);  // the index must follow the cloud
  sim::SplitMix64 rng(5);
  for (int q = 0; q < 200; ++q) {
    const Eigen::Vector3f p(0.1f * (rng.uniform() - 0.5f) * 2, 0.06f * (rng.uniform() - 0.5f) * 2, 0.05f * rng.uniform());
    int best = -1;
    float best_d = 1e9f;
    for (size_t i = 0; i < moved.tracking().size(); ++i) {
      const float d = (moved.tracking().points[i] - p).norm();
      if (d < best_d) best_d = d, best = static_cast<int>(i);
    }
    const NearestResult r = moved.nearest(p);
    EXPECT_NEAR(r.distance, best_d, 1e-6f);
    EXPECT_TRUE(r.index == best || std::abs((moved.tracking().points[r.index] - p).norm() - best_d) < 1e-6f);
  }
}

TEST(ObjectModel, GridSampleIsWithinACellDiagonalOfTheNearest) {
  // grid_sample(p): the sample nearest to the centre of p's 2 mm cell. By the triangle inequality
  // it is at most a cell diagonal (2 mm · √3 = 3.46 mm) farther from p than the nearest sample
  // (brute force). The grid spans the bounds + fast_margin (12 mm) and keeps cells within
  // margin + a cell of the surface: a point within 10 mm of the surface inside the bounds + 10 mm
  // is on it, a point beyond the bounds + 14 mm (the grid's last cell may overhang by < 2 mm) is
  // off it (-1).
  const ObjectModel m("car", sim::toy_car());
  sim::SplitMix64 rng(7);
  int on_grid = 0;
  for (int q = 0; q < 300; ++q) {
    const Eigen::Vector3f p(0.12f * (rng.uniform() - 0.5f) * 2, 0.08f * (rng.uniform() - 0.5f) * 2, 0.07f * rng.uniform() - 0.01f);
    float best_d = 1e9f;
    for (const auto& s : m.tracking().points) best_d = std::min(best_d, (s - p).norm());
    const int g = m.grid_sample(p);
    const Aabb& b = m.bounds();
    auto within = [&](float grow) { return (p.array() >= b.min.array() - grow).all() && (p.array() <= b.max.array() + grow).all(); };
    if (!within(0.014f)) {
      EXPECT_EQ(g, -1) << p.transpose();
    }
    if (within(0.010f) && best_d <= 0.010f) {
      EXPECT_GE(g, 0) << p.transpose();
    }
    if (g < 0) continue;
    ++on_grid;
    EXPECT_LE((m.tracking().points[static_cast<size_t>(g)] - p).norm(), best_d + 0.00347f) << p.transpose();
  }
  EXPECT_GT(on_grid, 50);
}

TEST(ObjectModel, NearestFastIsTheExactNearestSampleWhereItSaysSo) {
  // nearest_fast() within ObjectModelConfig::exact_shell (5 mm) of the surface: the nearest of the
  // cell's candidate samples, flagged `exact`. Against brute force over the whole tracking cloud,
  // on the three shapes tracking meets (a box's flat faces and sharp edges, the relief's and the
  // car's curved ones): the same distance and the same point-to-plane residual (what ICP's
  // iterations use) wherever `exact` is set. The two are computed by the same float operations on
  // the same sample, so the tolerance is float rounding at centimetres (1e-7 m); a different
  // sample at the same distance (a tie) would agree in distance but not, in general, in residual.
  // And the claim is not vacuous: every point within 3 mm of the surface is exact (its cell's
  // centre is within 3 mm + half a cell diagonal, 1.73 mm, < 5 mm of a sample).
  struct Shape {
    const char* name;
    TriangleMesh mesh;
  };
  const Shape shapes[] = {{"box", sim::box(0.05f, 0.05f, 0.02f)}, {"relief", sim::relief_map()}, {"car", sim::toy_car()}};
  for (const auto& shape : shapes) {
    SCOPED_TRACE(shape.name);
    const ObjectModel m(shape.name, shape.mesh);
    const PointSet& cloud = m.tracking();
    sim::SplitMix64 rng(11);
    int exact = 0, near = 0;
    for (int q = 0; q < 1500; ++q) {
      // Near a random sample: along its normal by up to ±7 mm, sideways by up to ±2 mm (the
      // points ICP sees: noise, flying pixels, a pose a few millimetres off; edges included).
      const size_t s = static_cast<size_t>(rng.uniform() * static_cast<float>(cloud.size() - 1));
      const Eigen::Vector3f t1 = cloud.normals[s].unitOrthogonal(), t2 = cloud.normals[s].cross(t1);
      const Eigen::Vector3f p = cloud.points[s] + rng.uniform(-0.007f, 0.007f) * cloud.normals[s] +
                                rng.uniform(-0.002f, 0.002f) * t1 + rng.uniform(-0.002f, 0.002f) * t2;
      size_t best = 0;
      float best_d = 1e9f;
      for (size_t i = 0; i < cloud.size(); ++i) {
        const float d = (cloud.points[i] - p).norm();
        if (d < best_d) best_d = d, best = i;
      }
      const NearestResult r = m.nearest_fast(p);
      ASSERT_GE(r.index, 0);
      if (best_d <= 0.003f) {
        ++near;
        EXPECT_TRUE(r.exact) << p.transpose() << " at " << best_d;
      }
      if (!r.exact) continue;
      ++exact;
      const auto i = static_cast<size_t>(r.index);
      EXPECT_NEAR(r.distance, best_d, 1e-7f) << p.transpose();
      EXPECT_NEAR((p - cloud.points[i]).dot(cloud.normals[i]), (p - cloud.points[best]).dot(cloud.normals[best]), 1e-7f)
          << p.transpose() << ": sample " << i << " instead of " << best;
    }
    EXPECT_GT(near, 500);
    EXPECT_GE(exact, near);
  }
}

TEST(ObjectModel, GridSampleIsTheKdTreesNearestToEveryCellCentre) {
  // The grid is built block by block (a candidate list per 8 mm block, every cell's sample from
  // it) instead of one k-d query per cell; it must hold what the per-cell queries gave: at every
  // cell centre the sample nearest to it (the k-d tree's, compared by distance so that an exact
  // tie may pick either), and -1 exactly where that sample is farther than fast_margin + a cell.
  // The centres are computed as the build computes them (ObjectModelConfig defaults).
  for (const bool car : {false, true}) {
    const ObjectModel m(car ? "car" : "box", car ? sim::toy_car() : sim::box(0.05f, 0.05f, 0.02f));
    const ObjectModelConfig cfg;
    const Eigen::Vector3f grid_min = m.bounds().min.array() - cfg.fast_margin;
    const Eigen::Vector3f extent = m.bounds().max.array() + cfg.fast_margin - grid_min.array();
    const float cell = cfg.tracking_spacing, inv_cell = 1.0f / cell;
    const int nx = static_cast<int>(std::ceil(extent.x() * inv_cell)), ny = static_cast<int>(std::ceil(extent.y() * inv_cell)),
              nz = static_cast<int>(std::ceil(extent.z() * inv_cell));
    const float keep = cfg.fast_margin + cell;
    int on = 0, off = 0, wrong = 0;
    for (int z = 0; z < nz; ++z)
      for (int y = 0; y < ny; ++y)
        for (int x = 0; x < nx; ++x) {
          const Eigen::Vector3f c = grid_min + cell * Eigen::Vector3f(x + 0.5f, y + 0.5f, z + 0.5f);
          const NearestResult kd = m.nearest(c);
          const int g = m.grid_sample(c);
          if (kd.distance * kd.distance > keep * keep) {
            ++off;
            wrong += g != -1;
            continue;
          }
          ++on;
          wrong += g < 0 || (m.tracking().points[static_cast<size_t>(g)] - c).norm() != (m.tracking().points[static_cast<size_t>(kd.index)] - c).norm();
        }
    EXPECT_EQ(wrong, 0) << (car ? "car" : "box") << ": " << on << " cells on the grid, " << off << " off";
    EXPECT_GT(on, 10000);
    EXPECT_GT(off, 100);
  }
}

TEST(ObjectModel, BatchNearestFastIsTheSinglePointFormBitForBit) {
  // The span form of nearest_fast() (prefetching the grid cells and candidate lists of the queries
  // ahead) must answer exactly as the single-point form: index, the distance's bits and `exact`.
  // The queries mix the three ways a look-up goes: within the exact shell (candidate list), 5–12 mm
  // off the surface (the walk), and far outside the grid (the k-d tree), in random order so that
  // consecutive queries are in unrelated cells; each way must occur. Batches of 0, 1, 5 (shorter
  // than the prefetch distances), 17 and all points are checked, each against the single form.
  struct Shape {
    const char* name;
    TriangleMesh mesh;
  };
  const Shape shapes[] = {{"box", sim::box(0.05f, 0.05f, 0.02f)}, {"car", sim::toy_car()}};
  for (const auto& shape : shapes) {
    SCOPED_TRACE(shape.name);
    const ObjectModel m(shape.name, shape.mesh);
    const PointSet& cloud = m.tracking();
    sim::SplitMix64 rng(23);
    std::vector<Eigen::Vector3f> q;
    for (int i = 0; i < 3000; ++i) {
      const size_t s = static_cast<size_t>(rng.uniform() * static_cast<float>(cloud.size() - 1));
      const float u = rng.uniform();
      if (u < 0.15f) {  // far outside: 5–50 cm from a sample in a random direction
        const Eigen::Vector3f d = Eigen::Vector3f(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)).normalized();
        q.push_back(cloud.points[s] + rng.uniform(0.05f, 0.5f) * d);
        continue;
      }
      const float off = u < 0.45f ? rng.uniform(0.005f, 0.012f) * (rng.uniform() < 0.5f ? -1.0f : 1.0f) : rng.uniform(-0.004f, 0.004f);
      const Eigen::Vector3f t1 = cloud.normals[s].unitOrthogonal(), t2 = cloud.normals[s].cross(t1);
      q.push_back(cloud.points[s] + off * cloud.normals[s] + rng.uniform(-0.002f, 0.002f) * t1 + rng.uniform(-0.002f, 0.002f) * t2);
    }
    std::vector<NearestResult> single(q.size());
    int exact = 0, walk = 0, off_grid = 0;
    for (size_t i = 0; i < q.size(); ++i) {
      single[i] = m.nearest_fast(q[i]);
      if (single[i].exact && m.grid_sample(q[i]) >= 0) ++exact;
      else if (m.grid_sample(q[i]) >= 0) ++walk;
      else ++off_grid;
    }
    EXPECT_GT(exact, 1000);
    EXPECT_GT(walk, 200);
    EXPECT_GT(off_grid, 200);
    for (const size_t n : {size_t{0}, size_t{1}, size_t{5}, size_t{17}, q.size()}) {
      SCOPED_TRACE(n);
      std::vector<NearestResult> batch(n, NearestResult{-7, 1.0f, true});
      m.nearest_fast(std::span<const Eigen::Vector3f>(q.data(), n), batch);
      int differ = 0;
      for (size_t i = 0; i < n; ++i)
        differ += batch[i].index != single[i].index || batch[i].exact != single[i].exact ||
                  std::bit_cast<std::uint32_t>(batch[i].distance) != std::bit_cast<std::uint32_t>(single[i].distance);
      EXPECT_EQ(differ, 0);
    }
    std::vector<NearestResult> wrong(2);
    EXPECT_THROW(m.nearest_fast(std::span<const Eigen::Vector3f>(q.data(), 3), wrong), std::invalid_argument);
  }
}

TEST(ObjectModel, EmptyMeshIsAnError) { EXPECT_THROW(ObjectModel("x", TriangleMesh{}), std::invalid_argument); }

}  // namespace
}  // namespace flowput::perception
