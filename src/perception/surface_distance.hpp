#pragma once
// The distance perception uses between a point and a model's surface (recognition's scores,
// the body points kept for a track's ICP, the points a carried object explains).

#include <cmath>
#include <cstddef>

#include <Eigen/Core>

#include "perception/object_model.hpp"

namespace flowput::perception {

// Within this of its nearest tracking sample (metres) a point is measured to the sample's
// tangent plane, so that the model's 2 mm sampling adds no distance of its own; farther, to the
// sample itself.
inline constexpr float kTangentPlaneReach = 0.004f;

// Distance of q (object frame) to the model's surface, given q's nearest tracking sample `nn`
// (model.nearest or model.nearest_fast; nn.index must be >= 0).
inline float surface_distance(const ObjectModel& model, const Eigen::Vector3f& q, const NearestResult& nn) {
  const auto i = static_cast<std::size_t>(nn.index);
  return nn.distance <= kTangentPlaneReach ? std::abs((q - model.tracking().points[i]).dot(model.tracking().normals[i]))
                                           : nn.distance;
}

}  // namespace flowput::perception
