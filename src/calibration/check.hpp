#pragma once
// Re-validating a stored calibration against the current scene with a short pattern sequence
// (patterns.hpp, check_sequence: 14 frames): the stored model predicts, for every camera pixel
// with depth, the projector pixel that should light it; the patterns' bits pin the actual one
// (within ±2^k pixels of the prediction). Then:
//   - the camera: the table plane from the current depth against the stored plane
//     (perception's check_table_plane: tilt and shift beyond its limits → moved);
//   - the projector: the stored intrinsics with a re-solved pose (LM from the stored pose) —
//     how far it moved relative to the camera — and the stored model's reprojection error.
//
// Thread safety: pure function.
#include <string>

#include "calibration/calibration_file.hpp"
#include "calibration/correspondences.hpp"
#include "calibration/patterns.hpp"

namespace flowput::calibration {

struct CheckConfig {
  PatternConfig patterns;
  CorrespondenceConfig correspondences;   // max_fit_rms_px and max_decode_residual_px are doubled (2-px cells)
  double max_median_px = 1.0;             // projector px: the stored model's median error above → moved
  double max_shift_m = 0.002;             // metres of projector movement (relative to the camera) → moved
  double max_rotation_deg = 0.2;          // degrees of projector rotation → moved
};

struct CheckResult {
  bool ok = false;                 // the check could be made
  std::string reason;              // why not
  bool camera_moved = false;
  bool projector_moved = false;
  int points = 0;
  double median_px = 0, p95_px = 0;  // the stored model's error on the current scene
  double projector_shift_m = 0, projector_rotation_deg = 0;  // re-solved vs stored, camera frame
  float plane_tilt_deg = 0, plane_offset_m = 0;
  std::string summary;             // one line per finding, with what to do
};

// `capture`: the check sequence (check_sequence(width, height, cfg.patterns.check_bits)).
CheckResult check_calibration(const Calibration& stored, const PatternCapture& capture, const CheckConfig& cfg = {});

}  // namespace flowput::calibration
