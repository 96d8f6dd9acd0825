#pragma once
// The calibration file `serve` loads: the depth camera (intrinsics, its pose over the table, the
// table plane) and the projector (intrinsics, distortion, pose). YAML, metres, 4×4 row-major
// poses named by their frames. Format (docs/CALIBRATION.md):
//
//   flowput_calibration: 1
//   camera:    {width, height, fx, fy, cx, cy, distortion: [k1, k2, p1, p2, k3],
//               T_table_camera: [16 numbers]}
//   table_plane: {normal_camera: [nx, ny, nz], d_m: d}     # n·p + d = 0 in the camera frame
//   projector: {width, height, fx, fy, cx, cy, distortion: [5], T_table_projector: [16]}
//   quality:   {reprojection_median_px, reprojection_p95_px, coverage, correspondences, views,
//               source}                                    # informative, optional
//
// Unknown keys are errors, as in scenario files.
#include <filesystem>
#include <string>

#include "core/camera_model.hpp"
#include "core/plane.hpp"
#include "core/pose.hpp"

namespace flowput::calibration {

struct CalibrationQuality {
  double reprojection_median_px = 0;
  double reprojection_p95_px = 0;
  double coverage = 0;              // 0..1 of the projector image with correspondences
  int correspondences = 0;          // inliers
  int views = 0;
  std::string source;
};

struct Calibration {
  static constexpr int kFormatVersion = 1;
  CameraModel camera;
  Pose T_table_camera = Pose::Identity();
  Plane table_plane_camera;
  CameraModel projector;
  Pose T_table_projector = Pose::Identity();
  CalibrationQuality quality;

  Pose T_camera_projector() const { return T_table_camera.inverse() * T_table_projector; }
};

// Throws InputError(file, ...) when it cannot be written.
void save_calibration(const std::filesystem::path& file, const Calibration& c);
// Throws InputError whose where() is "FILE:LINE" and whose message names the key: a missing
// file, a YAML syntax error, a missing or unknown key, a wrong type or count, a camera model
// that is unusable (fx ≤ 0, ...), a pose that is not rigid, a plane normal that is not unit.
Calibration load_calibration(const std::filesystem::path& file);
Calibration parse_calibration(const std::string& yaml_text, const std::string& where);

}  // namespace flowput::calibration
