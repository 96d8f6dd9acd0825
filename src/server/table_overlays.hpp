#pragma once
// Outlines on the table for the API's inspector calls (Surface/GetTable, Models/ListModels): the
// projector image's border on the table plane, and a mesh's footprint seen from above.
// Pure geometry, no state.
#include <Eigen/Core>
#include <vector>

#include "core/camera_model.hpp"
#include "core/mesh.hpp"
#include "core/pose.hpp"

namespace flowput::server {

// The projector image's border (pixel edges: the outer corners of the corner pixels) as rays
// through the projector's model (its distortion included), met with the table plane z = 0:
// `per_edge` points per image edge from the top-left corner, clockwise in the image (top edge
// left to right, right edge down, bottom right to left, left up). Rays that do not reach the table
// (parallel to it or going up) are left out. Table frame, metres.
std::vector<Eigen::Vector2f> projector_frame_on_table(const CameraModel& projector, const Pose& T_table_projector, int per_edge = 8);

// The convex hull of the mesh's vertices with z dropped (object frame, metres), counter-clockwise
// (x right, y up), at most `max_vertices` vertices used (evenly subsampled beyond). Empty for a mesh
// with fewer than 3 distinct vertices in plan.
std::vector<Eigen::Vector2f> footprint_hull(const TriangleMesh& mesh, size_t max_vertices = 20000);

}  // namespace flowput::server
