#pragma once
// The table plane in the camera frame: found once on the (mostly) empty table by RANSAC followed
// by a least-squares fit on the inliers, and checked later to notice a camera that has moved
// (the stored plane no longer fits the frame).
//
// Frames: points in the camera frame (OpenCV: x right, y down, z forward), metres. The table
// frame has z up (towards the camera), its origin where the camera's optical axis meets the
// plane, and x along the camera's x axis projected onto the plane.
//
// Pure functions: deterministic for a given seed, no shared state, safe to call concurrently.
#include <cstdint>
#include <string>
#include <vector>

#include "core/plane.hpp"
#include "core/point_set.hpp"
#include "core/pose.hpp"

namespace flowput::perception {

struct TablePlaneConfig {
  int ransac_iterations = 300;         // RANSAC hypotheses (3-point samples)
  int ransac_sample_points = 4000;     // points each hypothesis is scored on (a fixed subsample)
  float inlier_band = 0.006f;          // metres: |distance| below this is an inlier (≈ 4.5σ of
                                       //   the Kinect v2 at 0.95 m, 1.26 mm, plus its 1 mm steps)
  int refine_iterations = 3;           // least-squares refits, each re-selecting the inliers
  float min_inlier_share = 0.3f;       // 0..1 of the finite points: below this, no table found
  int min_points = 500;                // finite points needed at all
  std::uint64_t seed = 1;              // RANSAC's random sampling; same seed, same result

  // check_table_plane
  float check_search_band = 0.02f;     // metres: points this close to the stored plane re-fit it
  float max_tilt_deg = 0.5f;           // degrees between stored and re-fitted normal → moved
  float max_offset_m = 0.003f;         // metres of plane shift at the table origin → moved
  float min_check_inlier_share = 0.2f; // 0..1: fewer points on the stored plane → moved
};

struct TablePlaneFit {
  bool ok = false;
  std::string reason;                  // why not, when !ok
  Plane plane_camera;                  // normal towards the camera (d > 0 = camera height)
  Pose T_camera_table = Pose::Identity();
  float rms = 0;                       // metres, of the inliers' distances
  int inliers = 0;
  float inlier_share = 0;              // inliers / finite points, 0..1
};

// One frame (organised or not; NaN points are skipped).
TablePlaneFit fit_table_plane(const PointSet& points_camera, const TablePlaneConfig& cfg = {});
// Several frames of the same, (mostly) empty table from a still camera, pooled into one fit:
// the frame-to-frame noise (and the sensor's per-frame wobble) averages out.
TablePlaneFit fit_table_plane(const std::vector<PointSet>& frames, const TablePlaneConfig& cfg = {});

// The table frame of a plane: see the top of this file. Falls back to the perpendicular foot
// of the camera centre when the optical axis (nearly) misses the plane.
Pose table_pose_from_plane(const Plane& plane_camera);

struct PlaneCheck {
  bool moved = false;
  float inlier_share = 0;       // finite points within inlier_band of the stored plane, 0..1
  float median_offset_m = 0;    // median signed distance of the near-plane points to the stored plane
  float tilt_deg = 0;           // angle between the stored and the re-fitted plane
  float offset_m = 0;           // re-fitted plane's height at the table origin, stored frame
  std::string reason;           // why moved (or why the check could not be made)
};

// Re-fits the plane locally (points within check_search_band of the stored plane, then
// inlier_band of the re-fit) and says whether it tilted or shifted beyond the limits. Objects,
// hands and clutter above the table do not count against the plane.
PlaneCheck check_table_plane(const PointSet& points_camera, const TablePlaneFit& stored,
                             const TablePlaneConfig& cfg = {});

// Least squares on the points within cfg.inlier_band of `guess` (camera frame), re-selecting the
// inliers refine_iterations times: the plane a close guess (a table pose a few millimetres or
// tenths of a degree off) is corrected to. ok when at least cfg.min_points are inliers.
// T_camera_table is table_pose_from_plane of the result; correct_table_pose keeps a given frame.
TablePlaneFit refit_table_plane(const std::vector<Eigen::Vector3f>& points_camera, const Plane& guess,
                                const TablePlaneConfig& cfg = {});

// The table frame `T_camera_table` moved onto `plane_camera` by the smallest rotation (its z axis
// onto the plane's normal) and the shift of its origin along the normal onto the plane: x, y and
// the origin stay where the given frame had them, as nearly as the plane allows.
Pose correct_table_pose(const Pose& T_camera_table, const Plane& plane_camera);

}  // namespace flowput::perception
