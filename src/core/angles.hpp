#pragma once
// π, degrees, angle wrapping and the yaw of a pose: once for the whole project. Radians
// everywhere; degrees only at the edges (configuration, printed numbers) through kDeg.
//
// Include this from .cpp files, not from public headers: files of other modules that still keep
// their own kPi or yaw_of in an unnamed namespace would see both and be ambiguous.
#include <Eigen/Core>
#include <cmath>
#include <numbers>

#include "core/pose.hpp"

namespace flowput {

inline constexpr float kPi = std::numbers::pi_v<float>;                 // π, float (the project's points and poses)
inline constexpr double kPiD = std::numbers::pi;                        // π, double
inline constexpr float kDeg = static_cast<float>(std::numbers::pi / 180);  // radians per degree, float (rounded once)
inline constexpr double kDegD = std::numbers::pi / 180;                 // radians per degree, double

// a wrapped into [−π, π] by whole turns (fmod, then at most one turn either way): the signed
// shorter way from 0 to the direction a. Exact for |a| < 2π up to the one subtraction.
template <typename T>
T wrap_angle(T a) {
  constexpr T pi = std::numbers::pi_v<T>;
  T d = std::fmod(a, 2 * pi);
  if (d > pi) d -= 2 * pi;
  if (d < -pi) d += 2 * pi;
  return d;
}

// The heading of a rotation about the table's z: the angle of its x axis in the xy-plane,
// atan2(R(1,0), R(0,0)) in [−π, π]. For planar_pose(x, y, z, yaw) it is yaw wrapped.
inline float yaw_of(const Eigen::Matrix3f& R) { return std::atan2(R(1, 0), R(0, 0)); }
inline float yaw_of(const Pose& T) { return std::atan2(T.linear()(1, 0), T.linear()(0, 0)); }

}  // namespace flowput
