#pragma once
// From what the cameras saw under the patterns to 3D–2D correspondences: a point in the depth
// camera's frame and the projector pixel that lit it.
//
// Sub-pixel projector coordinates: the simulator (and a real camera, up to blur) gives each
// camera pixel one integer projector pixel, and one camera pixel spans 2–3 projector pixels
// here, so decoded values are quantised by ±0.5 px. Around each camera pixel a local affine map
// camera pixel → projector pixel is fitted to the decoded neighbours on the same surface (the
// local-homography idea of Moreno & Taubin 2012, to first order), and evaluated at the centre:
// the quantisation averages out over the window.
//
// 3D: depth averaged over all the frames of the view (the ToF noise is independent per frame),
// then a local plane through the window's points, intersected with the centre pixel's ray.
// Windows that straddle a depth edge or a decoding seam are dropped (their residuals tell).
//
// Frames: points in the depth camera's frame (OpenCV), metres; the colour image is registered to
// the depth camera (the same pixels). Thread safety: pure functions.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "calibration/patterns.hpp"
#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/pose.hpp"

namespace flowput::calibration {

// One static view of the scene under a pattern sequence.
struct PatternCapture {
  std::string name;                 // where it came from (a scenario, a folder)
  CameraModel camera;               // the depth camera; colour is registered to it
  std::vector<ColorImage> images;   // one per pattern frame, in sequence order
  std::vector<DepthImage> depth;    // any number of depth frames of the same static scene
};

struct CorrespondenceConfig {
  int stride = 2;                   // camera pixels between correspondences (both axes)
  int window_radius = 3;            // camera pixels: the (2r+1)² window of the local fits
  int min_window_samples = 16;      // decoded neighbours needed for a fit
  float max_decode_residual_px = 1.5f;  // projector px: neighbours off the affine fit by more are dropped
  float max_fit_rms_px = 0.6f;      // projector px: a window whose fit is worse is dropped
  float max_depth_jump_m = 0.01f;   // metres: neighbours this far from the centre's depth are another surface
  float max_plane_rms_m = 0.002f;   // metres: a window whose points do not lie on a plane is dropped
  float min_valid_depth_share = 0.5f;  // 0..1 of a pixel's depth frames that must be valid
  float max_temporal_std_m = 0.004f;   // metres: a pixel's depth spreading more over the frames is
                                       //   dropped (≈ 3σ of the Kinect v2 at 1 m: flying pixels)
};

struct Correspondence {
  Eigen::Vector3d p_camera;         // metres, depth camera frame
  Eigen::Vector2d projector_px;     // sub-pixel projector coordinate
  Eigen::Vector2i camera_px;        // where it was seen
  int view = 0;                     // index of the PatternCapture
};

// Mean of the valid depth values per pixel; 0 where fewer than min_valid_share of the frames are
// valid or the values spread more than max_temporal_std_m over time (flying pixels at edges).
DepthImage average_depth(const std::vector<DepthImage>& frames, float min_valid_share, float max_temporal_std_m);

std::vector<Correspondence> make_correspondences(const DecodedImage& decoded, const DepthImage& mean_depth,
                                                 const CameraModel& camera, int view,
                                                 const CorrespondenceConfig& cfg = {});

}  // namespace flowput::calibration
