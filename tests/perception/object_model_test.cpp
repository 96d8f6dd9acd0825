#include "perception/object_model.hpp"

#include <gtest/gtest.h>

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

TEST(ObjectModel, EmptyMeshIsAnError) { EXPECT_THROW(ObjectModel("x", TriangleMesh{}), std::invalid_argument); }

}  // namespace
}  // namespace flowput::perception
