#include "render/prediction.hpp"

#include <gtest/gtest.h>

#include "sim/random.hpp"

namespace flowput::render {
namespace {

TEST(Prediction, PredictPoseMovesAndTurnsOnTheTable) {
  const Pose T = planar_pose(0.1f, -0.2f, 0.0f, 0.3f);
  const Pose P = predict_pose(T, {0.25f, 0.0f, 0.0f}, 0.5f, 0.2);
  EXPECT_TRUE(P.translation().isApprox(Eigen::Vector3f(0.15f, -0.2f, 0.0f), 1e-6f));
  EXPECT_NEAR(rotation_distance(T, P), 0.1f, 1e-5f);
  // dt = 0 is the identity.
  EXPECT_TRUE(predict_pose(T, {1, 2, 3}, 4, 0).isApprox(T));
}

TEST(Prediction, RecoversConstantMotionExactly) {
  // Exact poses on a line with a constant turn: the least-squares slope is the velocity (float
  // rounding only), and the prediction is where the object then is.
  MotionEstimator est;
  const Eigen::Vector3f v(0.2f, -0.1f, 0.0f);
  const float w = 0.8f;
  auto truth = [&](double t) { return planar_pose(0.05f + v.x() * t, 0.1f + v.y() * t, 0, 3.0f + w * t); };  // yaw crosses π
  for (int k = 0; k < 10; ++k) est.add(truth(k / 30.0), k / 30.0);
  const Motion m = est.motion();
  EXPECT_GT(m.samples, 3);
  EXPECT_TRUE(m.velocity.isApprox(v, 1e-3f)) << m.velocity.transpose();
  EXPECT_NEAR(m.yaw_rate, w, 1e-3f);
  const Pose p = est.predict(9 / 30.0 + 0.155);
  EXPECT_LT(translation_distance(p, truth(9 / 30.0 + 0.155)), 1e-4f);
  EXPECT_LT(rotation_distance(p, truth(9 / 30.0 + 0.155)), 1e-3f);
}

TEST(Prediction, AveragesNoiseDownAndRestartsAfterAGap) {
  // 1 mm pose noise at 30 Hz over a 0.15 s window: the fitted velocity's error is about
  // σ·sqrt(12/(n³)) / dt ≈ 2 cm/s for n = 5; 3 cm/s bounds it with margin, which a difference of
  // two poses (≈ 4 cm/s σ) would often exceed.
  MotionEstimator est;
  sim::SplitMix64 rng(3);
  const float speed = 0.25f;
  for (int k = 0; k < 30; ++k) {
    const double t = k / 30.0;
    est.add(planar_pose(speed * static_cast<float>(t) + 0.001f * rng.gaussian(), 0.001f * rng.gaussian(), 0, 0), t);
  }
  EXPECT_NEAR(est.motion().velocity.x(), speed, 0.03f);
  // A lost track (0.5 s without a pose): the old motion is forgotten.
  est.add(planar_pose(0, 0, 0, 0), 2.0);
  EXPECT_EQ(est.motion().samples, 0);
  EXPECT_TRUE(est.predict(2.2).isApprox(planar_pose(0, 0, 0, 0)));
  EXPECT_THROW(est.add(planar_pose(0, 0, 0, 0), 1.0), std::invalid_argument);
  EXPECT_THROW(MotionEstimator().predict(0), std::logic_error);
}

}  // namespace
}  // namespace flowput::render
