#pragma once
// How far a projected texture lands from where it belongs, in metres on the object.
//
// A frame drawn with the object at T_drawn sends texture point p (object frame) along the
// projector ray through T_drawn * p. When the frame is shown the object is at T_true: that ray
// hits it at q, which is texture point T_true⁻¹ q. The misalignment of p is |T_true⁻¹ q − p|; a ray
// that misses the object (light fallen off its edge) is counted apart. Exact geometry (ray–mesh
// intersection), no rendering: the renderer's own accuracy is tested separately.
#include <vector>

#include "core/camera_model.hpp"
#include "core/mesh.hpp"
#include "core/pose.hpp"

namespace flowput::render {

struct Misalignment {
  double median_m = 0, p95_m = 0, max_m = 0;  // over the points whose ray hit the object
  int points = 0;                              // texture points the projector lit
  int missed = 0;                              // of those, rays that missed the object at T_true
};

// Points on the surface the projector sees from above: a grid every `spacing_m` over the mesh's
// top view, each the first hit of a ray straight down (object frame).
std::vector<Eigen::Vector3f> top_surface_samples(const TriangleMesh& mesh, float spacing_m);

// First intersection of the ray from + s·dir (s > 0) with the mesh at T_table_object; false when
// it misses.
bool intersect(const TriangleMesh& mesh, const Pose& T_table_object, const Eigen::Vector3f& from,
               const Eigen::Vector3f& dir, Eigen::Vector3f& hit_table);

// `points_object` that the projector (centre at T_table_projector's origin) sees unoccluded at
// T_drawn are measured; the others are skipped.
Misalignment texture_misalignment(const TriangleMesh& mesh, const std::vector<Eigen::Vector3f>& points_object,
                                  const Pose& T_drawn, const Pose& T_true, const Pose& T_table_projector);

}  // namespace flowput::render
