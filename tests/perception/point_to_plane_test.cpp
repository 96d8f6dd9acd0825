#include "perception/point_to_plane.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "core/angles.hpp"

namespace flowput::perception {
namespace {

// Correspondences with known pairing: target points y on planes with unit normals n, and the moving
// points x = T_true⁻¹ y (the target seen from a pose off by T_true).
struct PlaneSet {
  std::vector<Eigen::Vector3f> target, normal;
};

// Points on `planes` random planes through a 10 cm region, 60 points each.
PlaneSet random_planes(std::mt19937& rng, int planes) {
  std::uniform_real_distribution<float> u(-1, 1);
  PlaneSet s;
  for (int k = 0; k < planes; ++k) {
    const Eigen::Vector3f n = Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized();
    const Eigen::Vector3f c = 0.05f * Eigen::Vector3f(u(rng), u(rng), u(rng));
    const Eigen::Vector3f e1 = n.unitOrthogonal(), e2 = n.cross(e1);
    for (int i = 0; i < 60; ++i) {
      s.target.push_back(c + 0.05f * (u(rng) * e1 + u(rng) * e2));
      s.normal.push_back(n);
    }
  }
  return s;
}

Pose small_motion(std::mt19937& rng, float max_angle, float max_shift) {
  std::uniform_real_distribution<float> u(-1, 1);
  const Eigen::Vector3f axis = Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized();
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisf(max_angle * u(rng), axis).toRotationMatrix();
  T.translation() = max_shift * Eigen::Vector3f(u(rng), u(rng), u(rng));
  return T;
}

// T (target ← moving) after `steps` Gauss–Newton steps over the fixed pairing, from the identity.
Pose iterate(const PlaneSet& s, const std::vector<Eigen::Vector3f>& moving, const Eigen::Vector3f& pivot, int steps) {
  Pose T = Pose::Identity();
  for (int it = 0; it < steps; ++it) {
    PointToPlaneSystem sys;
    for (size_t i = 0; i < moving.size(); ++i) sys.add(T * moving[i], s.target[i], s.normal[i], pivot);
    const PointToPlaneStep step = solve_point_to_plane(sys);
    EXPECT_TRUE(step.finite);
    T = apply_point_to_plane_step(T, step.delta, pivot);
  }
  return T;
}

// The summed normal equations against Σ w J Jᵀ and Σ w J r written out with Eigen, J = ((x − o) × n, n).
TEST(PointToPlane, NormalEquationsAreTheSumOfTheOuterProducts) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.1f, 0.1f), uw(0, 1);
  PointToPlaneSystem sys;
  Matrix6d A = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();
  const Eigen::Vector3f o(0.01f, -0.02f, 0.03f);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3f x(u(rng), u(rng), u(rng)), y(u(rng), u(rng), u(rng));
    const Eigen::Vector3f n = Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized();
    const float w = uw(rng);
    sys.add(x, y, n, o, w);
    Vector6d J;
    J << ((x - o).cross(n)).cast<double>(), n.cast<double>();
    const double r = static_cast<double>((y - x).dot(n));
    A += static_cast<double>(w) * J * J.transpose();
    b += static_cast<double>(w) * J * r;
  }
  EXPECT_EQ(sys.count(), 200);
  // Both sums in doubles of the same float inputs, in another order: ≈ 200 ulp of entries ≲ 1.
  EXPECT_LT((sys.information() - A).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((sys.gradient() - b).cwiseAbs().maxCoeff(), 1e-12);
}

// A pure shift is linear in the residual: one step recovers it up to float rounding of the points.
TEST(PointToPlane, OneStepRecoversAShiftExactly) {
  for (unsigned seed = 1; seed <= 8; ++seed) {
    std::mt19937 rng(seed);
    const PlaneSet s = random_planes(rng, 4);
    const Pose T_true = Pose(Eigen::Translation3f(small_motion(rng, 0, 0.01f).translation()));
    std::vector<Eigen::Vector3f> moving;
    for (const auto& y : s.target) moving.push_back(T_true.inverse() * y);
    const Pose T = iterate(s, moving, Eigen::Vector3f::Zero(), 1);
    // Float points of ≈ 0.1 m (6e-9 m ulp), the residuals accurate to a few ulp: 1e-7 m.
    EXPECT_LT((T.translation() - T_true.translation()).norm(), 1e-7f) << "seed " << seed;
    EXPECT_LT((T.linear() - Eigen::Matrix3f::Identity()).cwiseAbs().maxCoeff(), 1e-7f) << "seed " << seed;
  }
}

// A known rigid motion (up to 5°, 1 cm) on three to six planes, pivots at the origin and off it:
// Gauss–Newton on the exact pairing converges to the motion (quadratically: 4 steps).
TEST(PointToPlane, RecoversAKnownRigidMotion) {
  for (unsigned seed = 1; seed <= 12; ++seed) {
    std::mt19937 rng(100 + seed);
    const PlaneSet s = random_planes(rng, 3 + static_cast<int>(seed % 4));
    const Pose T_true = small_motion(rng, 5 * kDeg, 0.01f);
    std::vector<Eigen::Vector3f> moving;
    for (const auto& y : s.target) moving.push_back(T_true.inverse() * y);
    const Eigen::Vector3f pivot = seed % 2 ? Eigen::Vector3f::Zero() : Eigen::Vector3f(0.02f, -0.03f, 0.01f);
    const Pose T = iterate(s, moving, pivot, 4);
    // Float poses and points: rotation entries and positions to ≈ 10 ulp of values ≲ 1 (1e-6), of 0.1 m (1e-7 m).
    EXPECT_LT((T.linear() - T_true.linear()).cwiseAbs().maxCoeff(), 1e-6f) << "seed " << seed;
    EXPECT_LT((T.translation() - T_true.translation()).norm(), 1e-6f) << "seed " << seed;
  }
}

// One plane (z = h) constrains the shift along z and the tilts about x and y; the shift in x, y and
// the turn about z are free. The step leaves those exactly unchanged and solves the others.
TEST(PointToPlane, OnePlaneLeavesItsFreeDirectionsUnchanged) {
  for (unsigned seed = 1; seed <= 8; ++seed) {
    std::mt19937 rng(200 + seed);
    std::uniform_real_distribution<float> u(-0.05f, 0.05f);
    PlaneSet s;
    for (int i = 0; i < 300; ++i) {
      s.target.emplace_back(u(rng), u(rng), 0.02f);
      s.normal.emplace_back(0, 0, 1);
    }
    // Moving points on a plane shifted by dz and tilted: a motion inside the constrained directions
    // (about the pivot on the plane) plus a shift and turn the plane cannot see.
    const float dz = 0.004f, tx = 2 * kDeg * u(rng) / 0.05f, ty = 2 * kDeg * u(rng) / 0.05f;
    const Eigen::Vector3f pivot(0.01f, -0.02f, 0.02f);
    std::vector<Eigen::Vector3f> moving;
    for (const auto& y : s.target) {
      // x = y − dz ẑ + a tilt about the pivot's x and y axes (its z-change only: a plane's view of a tilt).
      const Eigen::Vector3f l = y - pivot;
      moving.push_back(y + Eigen::Vector3f(0, 0, -dz - tx * l.y() + ty * l.x()));
    }
    PointToPlaneSystem sys;
    for (size_t i = 0; i < moving.size(); ++i) sys.add(moving[i], s.target[i], s.normal[i], pivot);
    const PointToPlaneStep step = solve_point_to_plane(sys);
    ASSERT_TRUE(step.finite);
    EXPECT_EQ(step.constrained, 3) << "seed " << seed;
    // The free columns of J are exactly zero (n = ẑ: ((x − o) × ẑ)_z = 0, n_x = n_y = 0): δ has no
    // component along them, to the eigenvectors' rounding (1e-15 relative) of a step ≲ 0.1.
    EXPECT_LT(std::abs(step.delta(2)), 1e-12) << "turn about z, seed " << seed;
    EXPECT_LT(std::abs(step.delta(3)), 1e-12) << "shift in x, seed " << seed;
    EXPECT_LT(std::abs(step.delta(4)), 1e-12) << "shift in y, seed " << seed;
    // The constrained ones are linear here (the moving points are on a plane through the
    // target's z-map, built from the linearised motion): solved to float rounding of the points.
    EXPECT_NEAR(step.delta(5), dz, 1e-7) << "seed " << seed;
    EXPECT_NEAR(step.delta(0), tx, 1e-5) << "seed " << seed;
    EXPECT_NEAR(step.delta(1), ty, 1e-5) << "seed " << seed;
    // A pose whose origin is the pivot keeps its x and y through the step.
    Pose T = Pose::Identity();
    T.translation() = pivot;
    const Pose T1 = apply_point_to_plane_step(T, step.delta, pivot);
    EXPECT_EQ(T1.translation().x(), pivot.x());
    EXPECT_EQ(T1.translation().y(), pivot.y());
  }
}

TEST(PointToPlane, EmptyAndNonFiniteSystems) {
  const PointToPlaneStep empty = solve_point_to_plane(PointToPlaneSystem{});
  EXPECT_TRUE(empty.finite);
  EXPECT_EQ(empty.constrained, 0);
  EXPECT_EQ(empty.delta, Vector6d::Zero());
  PointToPlaneSystem bad;
  bad.add(Eigen::Vector3f(0, 0, std::numeric_limits<float>::quiet_NaN()), Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitZ(),
          Eigen::Vector3f::Zero());
  EXPECT_FALSE(solve_point_to_plane(bad).finite);
}

}  // namespace
}  // namespace flowput::perception
