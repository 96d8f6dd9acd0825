#include "calibration/calibrate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/depth_cloud.hpp"
#include "perception/table_plane.hpp"

namespace flowput::calibration {

std::pair<double, double> median_p95(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return {0, 0};
  std::sort(v.begin(), v.end());
  return {v[v.size() / 2], v[std::min(v.size() - 1, static_cast<size_t>(0.95 * v.size()))]};
}

CalibrationResult calibrate(const std::vector<PatternCapture>& views, const std::optional<Pose>& T_table_camera,
                            const CalibrationConfig& cfg) {
  using clock = std::chrono::steady_clock;
  CalibrationResult res;
  if (views.empty()) {
    res.diagnoses.push_back({"SOLVE_FAILED", "no views to calibrate from", "give at least one --source", true});
    return res;
  }
  const auto t0 = clock::now();
  DepthImage first_depth;
  for (size_t v = 0; v < views.size(); ++v) {
    const PatternCapture& cap = views[v];
    const DepthImage depth = average_depth(cap.depth, cfg.correspondences.min_valid_depth_share, cfg.correspondences.max_temporal_std_m);
    if (v == 0) first_depth = depth;
    const DecodedImage dec = decode_gray_code(cap.images, cfg.projector_width, cfg.projector_height, cfg.patterns);
    res.pattern_stats.push_back(pattern_stats(dec, depth, cap.name));
    for (auto& d : diagnose_patterns(res.pattern_stats.back(), cfg.diagnosis)) res.diagnoses.push_back(d);
    const auto pts = make_correspondences(dec, depth, cap.camera, static_cast<int>(v), cfg.correspondences);
    res.correspondences.insert(res.correspondences.end(), pts.begin(), pts.end());
  }
  res.seconds_decode = std::chrono::duration<double>(clock::now() - t0).count();

  const CameraModel& camera = views[0].camera;
  res.off_plane_share = off_plane_share(res.correspondences, cfg.diagnosis);
  for (auto& d : diagnose_geometry(res.off_plane_share, 0, cfg.diagnosis)) res.diagnoses.push_back(d);
  {
    std::vector<Eigen::Vector2d> px;
    for (const auto& c : res.correspondences) px.push_back(c.projector_px);
    res.coverage = projector_coverage(px, cfg.projector_width, cfg.projector_height, cfg.diagnosis.coverage_cell_px);
  }
  const bool fatal = std::any_of(res.diagnoses.begin(), res.diagnoses.end(), [](const Diagnosis& d) { return d.fatal; });
  if (fatal) {
    for (auto& d : diagnose_coverage(res.coverage, cfg.diagnosis)) res.diagnoses.push_back(d);
    return res;
  }

  const auto t1 = clock::now();
  res.solution = solve_projector(res.correspondences, cfg.projector_width, cfg.projector_height, cfg.solver);
  res.seconds_solve = std::chrono::duration<double>(clock::now() - t1).count();
  if (!res.solution.ok) {
    res.diagnoses.push_back({"SOLVE_FAILED", res.solution.reason,
                             "check the diagnoses above; with none, try more views with objects of different heights", true});
    return res;
  }
  std::vector<double> inlier_res;
  std::vector<Eigen::Vector2d> inlier_px;
  for (size_t i = 0; i < res.correspondences.size(); ++i)
    if (res.solution.inlier[i]) inlier_res.push_back(res.solution.residual_px[i]), inlier_px.push_back(res.correspondences[i].projector_px);
  std::tie(res.median_px, res.p95_px) = median_p95(inlier_res);
  res.coverage = projector_coverage(inlier_px, cfg.projector_width, cfg.projector_height, cfg.diagnosis.coverage_cell_px);
  for (auto& d : diagnose_coverage(res.coverage, cfg.diagnosis)) res.diagnoses.push_back(d);
  for (auto& d : diagnose_geometry(1, res.solution.fx_sigma_px / res.solution.projector.fx, cfg.diagnosis)) res.diagnoses.push_back(d);

  // The table: its plane from the first view; its frame given or from that plane.
  Calibration& c = res.calibration;
  c.camera = camera;
  const perception::TablePlaneFit plane = perception::fit_table_plane(depth_to_points(first_depth, camera));
  if (plane.ok) {
    c.table_plane_camera = plane.plane_camera;
  }
  if (T_table_camera) {
    c.T_table_camera = *T_table_camera;
    if (!plane.ok) c.table_plane_camera = Plane::from_pose(T_table_camera->inverse());
  } else if (plane.ok) {
    c.T_table_camera = plane.T_camera_table.inverse();
  } else {
    res.diagnoses.push_back({"SOLVE_FAILED", "no table plane found in the first view: " + plane.reason,
                             "the table must fill a good part of the camera's view in the first view", true});
    return res;
  }
  c.projector = res.solution.projector;
  c.T_table_projector = c.T_table_camera * res.solution.T_camera_projector;
  c.quality.reprojection_median_px = res.median_px;
  c.quality.reprojection_p95_px = res.p95_px;
  c.quality.coverage = res.coverage;
  c.quality.correspondences = res.solution.inliers;
  c.quality.views = static_cast<int>(views.size());
  for (const auto& v : views) c.quality.source += (c.quality.source.empty() ? "" : " ") + v.name;
  res.ok = true;
  return res;
}

}  // namespace flowput::calibration
