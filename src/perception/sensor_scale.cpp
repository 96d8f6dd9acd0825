#include "perception/sensor_scale.hpp"

#include <algorithm>
#include <cmath>

namespace flowput::perception {

namespace {
constexpr float kRefPixel = kKinectV2At95cm.pixel_m;
}

float kinect_v1_sigma(float z) { return 0.0012f + 0.0019f * (z - 0.4f) * (z - 0.4f); }

PreprocessConfig scaled_preprocess_config(const SensorScale& s, PreprocessConfig c) {
  const float px = s.pixel_m, sigma = s.noise_sigma_m;
  c.height_threshold = std::max(c.height_threshold, 1.98f * sigma);
  c.neighbour_radius = std::max({c.neighbour_radius, 2.88f * px, 4.0f * sigma});
  c.connect_distance = std::max({c.connect_distance, 3.8f * px, 5.0f * sigma});
  c.cluster_tolerance = std::max(c.cluster_tolerance, 7.7f * px);
  const float area_px = (kRefPixel / px) * (kRefPixel / px);
  c.min_cluster_points = std::max(10, static_cast<int>(std::lround(static_cast<float>(c.min_cluster_points) * std::min(1.0f, area_px))));
  return c;
}

TopViewConfig scaled_top_view_config(const SensorScale& s, TopViewConfig c) {
  c.min_height = std::max(c.min_height, 1.98f * s.noise_sigma_m);  // = the table threshold
  c.cell = std::max(c.cell, 1.5f * s.pixel_m);
  c.visible_spacing = std::max(c.visible_spacing, 1.5f * s.pixel_m);
  return c;
}

RecognitionConfig scaled_recognition_config(const SensorScale& s, RecognitionConfig c) {
  const float px = s.pixel_m, sigma = s.noise_sigma_m;
  c.max_mean_distance = std::max(c.max_mean_distance, 1.19f * sigma);
  c.coverage_radius = std::max({c.coverage_radius, 1.5f * px, 3.0f * sigma});
  c.score_voxel = std::max(c.score_voxel, 2.0f * px);
  c.coarse_voxel = std::max(c.coarse_voxel, 4.0f * px);
  for (float& f : c.fine_cutoffs) f = std::max(f, 4.5f * sigma);
  c.extent_tolerance = std::max(c.extent_tolerance, 6.0f * px);
  c.height_tolerance = std::max(c.height_tolerance, 6.0f * sigma);
  c.distance_cap = std::max(c.distance_cap, 8.0f * sigma);
  c.outlier_distance = std::max(c.outlier_distance, 4.0f * sigma);
  return c;
}

TrackerConfig scaled_tracker_config(const SensorScale& s, TrackerConfig c) {
  const float px = s.pixel_m, sigma = s.noise_sigma_m;
  c.noise_rms = std::max(c.noise_rms, 1.2f * sigma);
  c.range_tolerance = std::max(c.range_tolerance, 4.5f * sigma);
  c.visibility_cell = std::max(c.visibility_cell, 1.5f * px / s.depth_m);  // radians: 1.5 pixels
  return c;
}

}  // namespace flowput::perception
