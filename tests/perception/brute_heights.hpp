#pragma once
// The preprocessing tests' brute-force reference for step 1: per pixel, whether it is above the
// table by preprocess's own height expression, and its point in the table frame (set for every
// valid pixel; the tests read it only where `above`). Written out pixel by pixel, with no SIMD and
// no early exit, so the SIMD and scalar paths of preprocess are compared against the definition.
#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "core/image.hpp"
#include "core/pose.hpp"

namespace flowput::perception {

struct BruteHeights {
  std::vector<char> above;           // 1 where the pixel is more than height_threshold above the table
  std::vector<Eigen::Vector3f> p;    // table frame, metres (valid pixels)
};

inline BruteHeights brute_heights(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays, const Pose& T_table_camera,
                                  float height_threshold) {
  const Pose& T = T_table_camera;
  const size_t n = depth.size();
  BruteHeights b{std::vector<char>(n, 0), std::vector<Eigen::Vector3f>(n)};
  for (size_t i = 0; i < n; ++i) {
    const float z = depth.data[i];
    if (!(z > 0.0f) || !std::isfinite(z)) continue;
    const Eigen::Vector3f ray = rays[i];
    const float up_dot = T.linear()(2, 0) * ray.x() + T.linear()(2, 1) * ray.y() + T.linear()(2, 2) * ray.z();
    b.above[i] = z * up_dot + T.translation().z() > height_threshold;  // preprocess's height expression
    b.p[i] = T * (ray * z);
  }
  return b;
}

}  // namespace flowput::perception
