#pragma once
// The usual reasons a projector calibration fails or is poor, each checked by name with what to
// do about it. Calibration is where users of projector–camera toolkits struggle most, with
// errors that do not help ("calibrateCamera: assertion failed"); these say what is wrong.
//
//   SCENE_TOO_FLAT       the decoded points (nearly) all lie on one plane: focal length and
//                        distance cannot be told apart (a plane only fixes a homography).
//   PATTERNS_TOO_DARK    the camera sees too little difference between white and black
//                        (projector dim, camera exposure short, gain low) or decodes few lit pixels.
//   PATTERNS_WASHED_OUT  white saturates the camera or the black level is high (exposure long,
//                        room light strong, gamma): the stripes' edges are lost.
//   LOW_COVERAGE         the camera sees (decodes) too little of the projector's image: the
//                        intrinsics are extrapolated over the rest of it.
//   SOLVE_FAILED         the solver found no model (with the reason).
//
// Thread safety: pure functions.
#include <string>
#include <vector>

#include "calibration/correspondences.hpp"
#include "calibration/patterns.hpp"

namespace flowput::calibration {

struct DiagnosisConfig {
  float min_contrast = 25;              // grey levels: median white − black over the lit pixels
  float min_lit_share = 0.05f;          // 0..1 of the camera's valid pixels lit by white at all
  float min_decoded_share = 0.6f;       // 0..1 of the lit pixels that decode
  float max_saturated_share = 0.15f;    // 0..1 of the lit pixels with white ≥ 250
  float max_black_level = 150;          // grey levels: median black over the lit pixels (with
                                        //   contrast below min_contrast → washed out, not dark)
  float off_plane_m = 0.02f;            // metres from the dominant plane that count as "off" it
  float min_off_plane_share = 0.05f;    // 0..1 of the points that must be off the dominant plane
  double max_relative_fx_sigma = 0.002; // σ(fx)/fx from the solver's covariance above → too flat
  float min_coverage = 0.5f;            // 0..1 of the projector image's cells with points
  int coverage_cell_px = 32;            // projector pixels a side of a coverage cell
};

struct Diagnosis {
  std::string name;   // SCENE_TOO_FLAT, PATTERNS_TOO_DARK, PATTERNS_WASHED_OUT, LOW_COVERAGE, SOLVE_FAILED
  std::string what;   // the measurement, in numbers
  std::string todo;   // what to do
  bool fatal = false; // no usable calibration was (or could be) made
};

// What the camera saw of one view's patterns. `valid_pixels`: camera pixels with depth.
struct PatternStats {
  std::string view;
  int valid_pixels = 0;
  float lit_share = 0;        // of the valid pixels
  float decoded_share = 0;    // of the lit pixels
  float saturated_share = 0;  // of the lit pixels
  float median_contrast = 0, median_black = 0;
};
PatternStats pattern_stats(const DecodedImage& d, const DepthImage& depth, const std::string& view);

std::vector<Diagnosis> diagnose_patterns(const PatternStats& s, const DiagnosisConfig& cfg = {});

// Share of the points farther than off_plane_m from the plane that holds most of them.
float off_plane_share(const std::vector<Correspondence>& points, const DiagnosisConfig& cfg = {});
// Before solving (from the geometry) and after (from the solver's uncertainty of fx; pass 0 to skip).
std::vector<Diagnosis> diagnose_geometry(float off_plane, double relative_fx_sigma, const DiagnosisConfig& cfg = {});

// Share of the projector image's cells holding at least one point.
float projector_coverage(const std::vector<Eigen::Vector2d>& projector_px, int width, int height, int cell_px);
std::vector<Diagnosis> diagnose_coverage(float coverage, const DiagnosisConfig& cfg = {});

bool has(const std::vector<Diagnosis>& list, const std::string& name);

}  // namespace flowput::calibration
