#pragma once
// Latency compensation (§8.1: the Kinect and the projector add about 155 ms between the moment a
// pose is measured and the moment the light built from it reaches the table). An object is drawn
// at the pose it is predicted to have when the frame is shown: constant linear velocity and
// constant yaw rate about the table's z axis (things on a table slide and turn on it).
//
// MotionEstimator gets that velocity from the last measured poses when the tracker does not give
// one: a least-squares line through the positions (and unwrapped yaws) of the last `window_s`
// seconds, which averages the per-frame pose noise down instead of differencing two noisy poses.
// Pure computation; one estimator per tracked object, fed in time order; not thread-safe.
#include <deque>

#include "core/pose.hpp"

namespace flowput::render {

struct PredictionConfig {
  double latency_s = 0.155;   // seconds from the sensor's exposure to the light on the table (§8.1)
  double window_s = 0.15;     // seconds of past poses the velocity is fitted over
  int min_samples = 3;        // fewer poses in the window: velocity zero (no prediction)
  double max_gap_s = 0.25;    // a gap this long between poses restarts the history (a lost track)
};

// T moved on by `velocity` (m/s) and `yaw_rate` (rad/s, about the table's z axis through the
// object's origin) for dt seconds.
Pose predict_pose(const Pose& T_table_object, const Eigen::Vector3f& velocity, float yaw_rate, double dt_s);

struct Motion {
  Eigen::Vector3f velocity = Eigen::Vector3f::Zero();  // m/s, table frame
  float yaw_rate = 0;                                 // rad/s
  int samples = 0;                                    // poses the fit used (0: no estimate)
  // The fitted line at the last pose's time: less noisy than the last pose itself.
  Eigen::Vector3f position = Eigen::Vector3f::Zero();  // table frame, metres
  double yaw = 0;                                       // radians (unwrapped)
};

class MotionEstimator {
 public:
  explicit MotionEstimator(PredictionConfig cfg = {}) : cfg_(cfg) {}
  // Adds a measured pose; times must increase.
  void add(const Pose& T_table_object, double time_s);
  // Velocity and yaw rate at the last pose's time.
  Motion motion() const;
  // The pose predicted for `display_time_s`: the fitted motion carried on from the last pose's
  // time (the last pose itself when there are too few samples for a fit).
  Pose predict(double display_time_s) const;
  void clear() { history_.clear(); }

 private:
  struct Sample {
    double t;
    Eigen::Vector3f p;
    double yaw;  // unwrapped
    Pose T;
  };
  PredictionConfig cfg_;
  std::deque<Sample> history_;
};

}  // namespace flowput::render
