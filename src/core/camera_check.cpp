#include "core/camera_check.hpp"

#include <cmath>
#include <cstdio>

namespace flowput {

std::string camera_difference(const CameraModel& expected, const CameraModel& actual) {
  const auto size = [](const CameraModel& c) { return std::to_string(c.width) + "x" + std::to_string(c.height); };
  if (expected.width != actual.width || expected.height != actual.height)
    return "a " + size(expected) + " camera, the frames are " + size(actual);
  const auto far = [](double e, double a) { return std::abs(a - e) > 0.05 * std::abs(e); };
  if (far(expected.fx, actual.fx) || far(expected.fy, actual.fy)) {
    char s[160];
    std::snprintf(s, sizeof s, "a camera with fx %.1f fy %.1f, the frames' camera has fx %.1f fy %.1f", expected.fx, expected.fy,
                  actual.fx, actual.fy);
    return s;
  }
  return {};
}

}  // namespace flowput
