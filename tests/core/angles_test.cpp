#include "core/angles.hpp"

#include <gtest/gtest.h>

#include <random>

using namespace flowput;

TEST(Angles, ConstantsAreTheCorrectlyRoundedValues) {
  // Identities, not numbers typed in: 180 degrees are π, and the float constants are the double
  // ones rounded once (kDeg is π/180 rounded, not the float π divided by 180).
  EXPECT_EQ(kPi, static_cast<float>(kPiD));
  EXPECT_EQ(kDeg, static_cast<float>(kDegD));
  EXPECT_NEAR(180 * kDegD, kPiD, 1e-15);
  EXPECT_DOUBLE_EQ(std::cos(kPiD), -1.0);
}

// wrap_angle against its definition, for angles up to ±50 turns: the result lies in [−π, π],
// differs from the input by a whole number of turns, and points the same way.
template <typename T>
void check_wrap(T tol) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<T> u(-100 * std::numbers::pi_v<T>, 100 * std::numbers::pi_v<T>);
  for (int i = 0; i < 20000; ++i) {
    const T a = u(rng), w = wrap_angle(a);
    ASSERT_GE(w, -std::numbers::pi_v<T>) << a;
    ASSERT_LE(w, std::numbers::pi_v<T>) << a;
    const T turns = (a - w) / (2 * std::numbers::pi_v<T>);
    // tol: the rounding of fmod's and one subtraction's result, relative to |a| ≤ 100π.
    ASSERT_NEAR(turns, std::round(turns), tol) << a;
    ASSERT_NEAR(std::cos(w), std::cos(a), 10 * tol) << a;
    ASSERT_NEAR(std::sin(w), std::sin(a), 10 * tol) << a;
  }
  // Inside (−π, π) nothing changes; the ends stay at their end.
  for (T a : {T(0), T(1), T(-1), T(3), T(-3)}) EXPECT_EQ(wrap_angle(a), a);
  EXPECT_NEAR(wrap_angle(3 * std::numbers::pi_v<T>), std::numbers::pi_v<T>, 4 * tol);
}

TEST(Angles, WrapAngleIsTheInputLessWholeTurnsDouble) { check_wrap<double>(1e-12); }
TEST(Angles, WrapAngleIsTheInputLessWholeTurnsFloat) { check_wrap<float>(2e-5f); }

TEST(Angles, YawOfAPlanarPoseIsItsYawWrapped) {
  // Ground truth: the yaw planar_pose was built from; the matrix overload must agree with the
  // pose one. Tolerance: float rotation matrices (a few ulp of 1) and atan2 near ±π.
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-20.0f, 20.0f);
  for (int i = 0; i < 2000; ++i) {
    const float yaw = u(rng);
    const Pose T = planar_pose(u(rng), u(rng), u(rng), yaw);
    const float expected = wrap_angle(yaw);
    const float got = yaw_of(T);
    // Near ±π either end is right: compare the directions.
    ASSERT_NEAR(std::cos(got), std::cos(expected), 1e-5f) << yaw;
    ASSERT_NEAR(std::sin(got), std::sin(expected), 1e-5f) << yaw;
    ASSERT_EQ(yaw_of(Eigen::Matrix3f(T.linear())), got);
  }
}
