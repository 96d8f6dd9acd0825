#pragma once
// Sensor-dependent thresholds from the camera's intrinsics and noise instead of constants. The
// paper's values (the defaults of PreprocessConfig, RecognitionConfig, TrackerConfig) were tuned
// for a Kinect v2 at 0.95 m: 2.6 mm pixels on the table (f ≈ 366 px) and σ_z ≈ 1.26 mm. Each
// threshold here is written as a multiple of the pixel footprint or of σ_z that equals the
// paper's value for that sensor, and is never below it:
//   - table height threshold 2.5 mm ≈ 2 σ_z;
//   - isolated points: 5 neighbours within 7.5 mm ≈ 2.9 pixels, at least 4 σ_z (two noisy
//     neighbours differ by √2 σ_z in depth; 4 σ_z keeps ≈ 95 % of the true neighbours);
//   - connected pixels 1 cm ≈ 3.8 pixels or 5 σ_z; clusters merged across 2 cm ≈ 7.7 pixels;
//   - smallest cluster 30 pixels at 2.6 mm (2 cm²): the same area in this sensor's pixels;
//   - recognition: mean distance 1.5 mm ≈ 1.2 σ_z (the paper: 2 mm; the mean |N(0, σ)| is 0.8 σ, half of it from the
//     cluster, half from a scanned model); coverage radius 4 mm ≈ 1.5 pixels or 3 σ_z; voxels
//     5 mm / 1 cm ≈ 2 / 4 pixels; last ICP cut-off 6 mm ≈ 4.5 σ_z;
//   - tracking: expected residual 1.5 mm ≈ 1.2 σ_z, range tolerance 6 mm ≈ 4.5 σ_z, visibility
//     cell 4 mrad ≈ 1.5 pixels.
// Pure functions; thread-safe.
#include "perception/preprocess.hpp"
#include "perception/recognition.hpp"
#include "perception/tracker.hpp"

namespace flowput::perception {

struct SensorScale {
  float depth_m = 0.95f;           // working depth (metres along the optical axis)
  float pixel_m = 0.0026f;         // metres one pixel covers at the working depth (depth / focal length)
  float noise_sigma_m = 0.00126f;  // axial depth noise σ at the working depth, metres
};

// The reference the defaults were tuned for (Kinect v2 at 0.95 m).
inline constexpr SensorScale kKinectV2At95cm{};

// Kinect v1 axial noise, σ_z = 1.2 mm + 1.9 mm · (z/m − 0.4)² (Nguyen et al. 2012; shared/data README).
float kinect_v1_sigma(float depth_m);

PreprocessConfig scaled_preprocess_config(const SensorScale& s, PreprocessConfig base = {});
// `top_view` is the ModelDatabase's: its min_height must follow the table threshold.
TopViewConfig scaled_top_view_config(const SensorScale& s, TopViewConfig base = {});
RecognitionConfig scaled_recognition_config(const SensorScale& s, RecognitionConfig base = {});
TrackerConfig scaled_tracker_config(const SensorScale& s, TrackerConfig base = {});

}  // namespace flowput::perception
