#pragma once
// Object models from point clouds (a scan, or the object's points cut from a capture) instead of
// meshes: real users often have only a scan (issue 3). Additive to ObjectModel, which takes a
// mesh: the cloud becomes a mesh of surfels (one small triangle per point, in the point's tangent
// plane), which ObjectModel samples as it samples any mesh, so the tracking and fitness clouds
// carry the cloud's surface and normals.
//
//   cloud (file frame) --estimate_normals--> normals (PCA of the k nearest neighbours, each point
//   moved onto its local plane: the sensor's noise is not baked into the model)
//   --resting_frame(up)--> object frame with z up and the lowest point on z = 0, as recognition
//   and tracking expect (recognition.hpp) --surfel_mesh--> ObjectModel.
//
// Frames: the cloud in its file's frame; T_rest_file maps it into the model's resting frame (the
// ObjectModel's object frame). Metres. Pure functions; thread-safe.
#include <optional>
#include <string>

#include "core/mesh.hpp"
#include "core/point_set.hpp"
#include "core/pose.hpp"
#include "perception/object_model.hpp"

namespace flowput::perception {

struct NormalEstimationConfig {
  int neighbours = 16;                        // k nearest neighbours of the local plane fit
  bool project_to_plane = true;               // move each point onto its local plane (denoise)
  // Normals are turned to face this point (the camera centre of a capture, e.g. the origin of a
  // camera-frame cloud); without it, away from the cloud's centroid (right for the outside of a
  // convex-ish object, seen whole or from one side).
  std::optional<Eigen::Vector3f> viewpoint;
};

// Median distance of a point to its nearest neighbour (metres); 0 for fewer than two points.
float median_spacing(const std::vector<Eigen::Vector3f>& points);

// Estimates (or replaces) cloud.normals; with project_to_plane, also moves the points. Throws
// std::invalid_argument for fewer than neighbours + 1 finite points. Non-finite points are dropped.
void estimate_normals(PointSet& cloud, const NormalEstimationConfig& cfg = {});

// T_rest_file: rotates `up_file` (any length, file frame) onto +z, keeps the file's x axis as far
// as it can, puts the points' top-view centroid at x = y = 0 and the lowest point (its 0.5th
// percentile height, robust to a stray point) on z = 0.
Pose resting_frame(const std::vector<Eigen::Vector3f>& points_file, const Eigen::Vector3f& up_file);

// The rotation of resting_frame alone: rows x, y, z of the resting frame in the file frame, z the
// unit `up_file` (non-zero), x the file's x axis projected off it (its y axis when x is nearly up).
Eigen::Matrix3f rest_rotation(const Eigen::Vector3f& up_file);

// One triangle per point (circumradius `radius` metres, in the plane normal to the point's
// normal, wound so that its face normal is the point's normal). Needs cloud.normals.
TriangleMesh surfel_mesh(const PointSet& cloud, float radius);

struct CloudModelConfig {
  NormalEstimationConfig normals;
  bool reestimate_normals = false;   // estimate even when the cloud has normals
  float surfel_scale = 1.2f;         // surfel circumradius / the cloud's median spacing
  ObjectModelConfig model;
};

// An ObjectModel of a cloud that is already in its resting frame (z up, base on z = 0): normals
// estimated when absent (or asked for), surfels, sampling. Throws std::invalid_argument for a
// cloud too small to estimate normals on.
ObjectModel model_from_cloud(std::string name, PointSet cloud_rest, const CloudModelConfig& cfg = {});

}  // namespace flowput::perception
