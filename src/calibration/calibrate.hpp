#pragma once
// Camera ↔ projector calibration from Gray-code captures, top to bottom:
//   per view: average depth → decode the patterns → check them (dark / washed out) →
//             sub-pixel 3D–2D correspondences;
//   all views: check the geometry (too flat) → solve the projector (DLT, then robust LM) →
//             check coverage and the solver's certainty → the table plane and the file's contents.
//
// The table frame: `T_table_camera` when the source knows it (the simulator, a recording with
// flowput_scene.json), else from the table plane of the first view (perception's frame
// convention, perception/table_plane.hpp). The projector is solved in the camera frame; its table
// pose is T_table_camera · T_camera_projector.
//
// Thread safety: pure function.
#include <optional>
#include <vector>

#include "calibration/calibration_file.hpp"
#include "calibration/correspondences.hpp"
#include "calibration/diagnosis.hpp"
#include "calibration/patterns.hpp"
#include "calibration/projector_solver.hpp"

namespace flowput::calibration {

struct CalibrationConfig {
  int projector_width = 1280, projector_height = 800;  // pixels of the projector's image
  PatternConfig patterns;
  CorrespondenceConfig correspondences;
  SolverConfig solver;
  DiagnosisConfig diagnosis;
};

struct CalibrationResult {
  bool ok = false;                        // a calibration was made (it may still carry warnings)
  Calibration calibration;
  std::vector<Diagnosis> diagnoses;       // empty = nothing to complain about
  std::vector<PatternStats> pattern_stats;  // per view
  std::vector<Correspondence> correspondences;
  ProjectorSolution solution;             // residual_px / inlier per correspondence
  double median_px = 0, p95_px = 0;       // reprojection error over the inliers
  float coverage = 0;                     // 0..1 of the projector image (inliers)
  float off_plane_share = 0;
  double seconds_decode = 0, seconds_solve = 0;
};

CalibrationResult calibrate(const std::vector<PatternCapture>& views, const std::optional<Pose>& T_table_camera,
                            const CalibrationConfig& cfg = {});

// Median and 95th percentile of the finite values.
std::pair<double, double> median_p95(std::vector<double> values);

}  // namespace flowput::calibration
