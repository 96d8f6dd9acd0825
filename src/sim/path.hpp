#pragma once
// Motion along a path on the table: waypoints in the table frame (metres) walked at a constant
// speed (m/s), the object heading along the path. Corners between straight segments are taken as
// given (the polyline); curves are given as many waypoints (see arc()).
#include <Eigen/Core>
#include <vector>

#include "core/pose.hpp"

namespace flowput::sim {

struct PathState {
  Eigen::Vector2f position;  // table frame, metres
  float height = 0;          // metres above the table (a lifted, carried object); 0 on the table
  float tilt = 0;            // radians about the object's own x axis (after the heading)
  float heading = 0;         // radians, direction of travel (atan2 of the tangent)
  float distance = 0;        // metres walked since the start
  bool moving = false;       // false before the start and after the end
};

class Path {
 public:
  Path() = default;
  // Throws std::invalid_argument for fewer than 2 waypoints or speed <= 0.
  Path(std::vector<Eigen::Vector2f> waypoints, float speed, float start_time = 0);
  // A path that leaves the table: a height (metres) and a tilt (radians) per waypoint, both
  // interpolated like the position. The speed is along the 3D path (a vertical lift takes time);
  // the heading of a vertical segment is that of the nearest segment that moves across the table.
  // Throws std::invalid_argument when the sizes differ from the waypoints' or a height is < 0.
  Path(std::vector<Eigen::Vector2f> waypoints, std::vector<float> heights, std::vector<float> tilts, float speed, float start_time = 0);

  float length() const { return cumulative_.empty() ? 0 : cumulative_.back(); }
  float speed() const { return speed_; }
  float start_time() const { return start_time_; }
  float end_time() const { return start_time_ + length() / speed_; }
  const std::vector<Eigen::Vector2f>& waypoints() const { return points_; }

  // Where the path is at time t (seconds); before the start it waits at the first waypoint, after
  // the end at the last.
  PathState at(float t) const;

 private:
  std::vector<Eigen::Vector2f> points_;
  std::vector<float> heights_, tilts_;  // per waypoint (all 0 for a path on the table)
  std::vector<float> cumulative_;
  float speed_ = 0.1f;
  float start_time_ = 0;
};

// Waypoints along a circular arc (centre, radius, start and end angle in radians), every
// `step` metres.
std::vector<Eigen::Vector2f> arc(const Eigen::Vector2f& centre, float radius, float a0, float a1, float step = 0.005f);

// The test path of §8.2: 215 cm across the table, a nearly straight part (1), a narrow 180° turn
// (2) and a slightly sloped part (3). Centred on the table origin.
std::vector<Eigen::Vector2f> paper_test_path();

}  // namespace flowput::sim
