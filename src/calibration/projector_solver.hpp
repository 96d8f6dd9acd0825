#pragma once
// The projector's intrinsics and pose from 3D–2D correspondences (the projector as an inverse
// camera): a normalised DLT (OpenCV's RQ decomposition) for a first guess, then
// Levenberg–Marquardt over fx, fy, cx, cy, k1, k2 and the pose (OpenCV's lens model; k3 and
// tangential terms 0), repeated with the correspondences whose residual exceeds a robust
// threshold left out (trimmed refinement: mis-decoded pixels do not pull the solution).
// Our own LM rather than cv::calibrateCamera: for one view with tens of thousands of points,
// OpenCV 4.6's calibrateCamera allocates a (2N)² matrix (45 GB for 37 000 points).
//
// Every correspondence, of every view, is in the one depth-camera frame: camera and projector are
// fixed to each other, only the things on the table move between views, so the pose solved is
// one T_camera_projector for all of them.
//
// Thread safety: pure function.
#include <optional>
#include <string>
#include <vector>

#include "calibration/correspondences.hpp"
#include "core/camera_model.hpp"
#include "core/pose.hpp"

namespace flowput::calibration {

struct SolverConfig {
  bool solve_radial = true;         // k1, k2 of the projector lens (k3 and tangential stay 0)
  int robust_rounds = 3;            // refits, each dropping the outliers of the previous one
  double outlier_sigmas = 4.0;      // threshold = max(this · 1.4826 · MAD-based σ, min_outlier_px)
  double min_outlier_px = 1.0;      // projector pixels
  int max_points = 60000;           // evenly subsampled beyond this (LM's cost is linear in it)
};

struct ProjectorSolution {
  bool ok = false;
  std::string reason;               // why not, when !ok
  CameraModel projector;            // intrinsics and distortion
  Pose T_camera_projector = Pose::Identity();
  std::vector<double> residual_px;  // per input correspondence (NaN where subsampled away)
  std::vector<bool> inlier;         // per input correspondence
  int inliers = 0;
  double rms_px = 0;                // over the inliers
  double fx_sigma_px = 0;           // standard deviation of fx from the LM covariance
  double cx_sigma_px = 0, cy_sigma_px = 0;
};

ProjectorSolution solve_projector(const std::vector<Correspondence>& points, int proj_width, int proj_height,
                                  const SolverConfig& cfg = {});

// The projector's pose alone, its intrinsics fixed (for re-checking a stored calibration), from
// a guess near it; trimmed like solve_projector. Returns T_camera_projector.
Pose solve_projector_pose(const std::vector<Correspondence>& points, const CameraModel& projector,
                          const Pose& T_camera_projector_guess);

// Projector pixel of a camera-frame point through a solution's model (nullopt behind it).
std::optional<Eigen::Vector2d> project_to_projector(const CameraModel& projector, const Pose& T_camera_projector,
                                                    const Eigen::Vector3d& p_camera);

}  // namespace flowput::calibration
