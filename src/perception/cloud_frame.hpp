#pragma once
// A camera-frame point cloud as the depth frame preprocess() works on: the depth image, one ray
// per pixel and the intrinsics. Real data often comes as clouds (PCD, PLY), not depth images.
//
// - Organised clouds (width × height, NaN invalid: a Kinect capture): the depth of pixel i is
//   point i's z and its ray is p / z, exactly; the intrinsics (fx, cx, fy, cy) are fitted to the
//   valid points by least squares (u = fx x/z + cx), and give the rays of invalid pixels.
// - Unorganised clouds (a grid-subsampled capture): projected into a virtual pinhole camera at
//   the camera centre whose pixel footprint at the cloud's median depth is its median point
//   spacing (so neighbouring points are neighbouring pixels), nearest point per pixel.
//
// Frames: camera frame (OpenCV: x right, y down, z forward), metres. Pure function; thread-safe.
#include <vector>

#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/point_set.hpp"

namespace flowput::perception {

struct CloudFrameConfig {
  float max_depth = 0;                // metres; points farther are dropped (0: keep all)
  // Unorganised clouds: virtual pixel = this × the median point spacing at the median depth
  // (below 1 the image is a little denser than the cloud, so few pixels stay empty).
  float virtual_pixel_scale = 0.8f;
  int max_virtual_size = 2048;        // pixels, cap on the virtual image's width and height
};

struct CloudFrame {
  DepthImage depth;                   // metres along z, 0 = invalid
  std::vector<Eigen::Vector3f> rays;  // z = 1, row-major, one per pixel
  CameraModel camera;                 // fitted (organised) or chosen (virtual) intrinsics, no distortion
  bool virtual_camera = false;        // the cloud was unorganised and has been projected
  int valid = 0;                      // pixels with depth
  // Typical depth of the valid points (their median, metres) and the size of one pixel there
  // (metres): the scale the sensor-dependent thresholds are derived from (sensor_scale.hpp).
  float median_depth = 0;
  float pixel_at_median_depth = 0;
};

// Throws std::invalid_argument for a cloud with fewer than 100 finite points in front of the
// camera.
CloudFrame frame_from_cloud(const PointSet& cloud_camera, const CloudFrameConfig& cfg = {});

// The points of a CloudFrame's valid pixels (camera frame), for plane fits.
PointSet valid_points(const CloudFrame& frame);

}  // namespace flowput::perception
