#include "calibration/check.hpp"

#include <cmath>
#include <cstdio>
#include <limits>

#include "calibration/calibrate.hpp"
#include "calibration/projector_solver.hpp"
#include "core/depth_cloud.hpp"
#include "perception/table_plane.hpp"

namespace flowput::calibration {

CheckResult check_calibration(const Calibration& stored, const PatternCapture& cap, const CheckConfig& cfg) {
  CheckResult res;
  const CameraModel& cam = cap.camera;
  const DepthImage depth = average_depth(cap.depth, cfg.correspondences.min_valid_depth_share, cfg.correspondences.max_temporal_std_m);
  const Pose T_camera_projector = stored.T_camera_projector();
  // Prediction per camera pixel.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  Image<float> pu(depth.width, depth.height, nan), pv = pu;
  for (int y = 0; y < depth.height; ++y)
    for (int x = 0; x < depth.width; ++x) {
      const float z = depth.at(x, y);
      if (z <= 0) continue;
      const auto uv = project_to_projector(stored.projector, T_camera_projector, cam.unproject(x, y, z));
      if (!uv || uv->x() < -0.5 || uv->y() < -0.5 || uv->x() > stored.projector.width - 0.5 || uv->y() > stored.projector.height - 0.5)
        continue;
      pu.at(x, y) = static_cast<float>(uv->x());
      pv.at(x, y) = static_cast<float>(uv->y());
    }
  const DecodedImage dec = decode_check_sequence(cap.images, stored.projector.width, stored.projector.height, pu, pv, cfg.patterns);
  CorrespondenceConfig cc = cfg.correspondences;
  cc.max_fit_rms_px *= 2;
  cc.max_decode_residual_px *= 2;
  const std::vector<Correspondence> pts = make_correspondences(dec, depth, cam, 0, cc);
  res.points = static_cast<int>(pts.size());
  if (pts.size() < 50) {
    res.reason = "only " + std::to_string(pts.size()) + " camera pixels decode the check patterns (" +
                 std::to_string(dec.lit_pixels) + " lit): is the projector on, showing them, aimed at the table?";
    return res;
  }
  std::vector<double> err;
  for (const auto& c : pts) {
    const auto uv = project_to_projector(stored.projector, T_camera_projector, c.p_camera);
    err.push_back(uv ? (*uv - c.projector_px).norm() : std::nan(""));
  }
  std::tie(res.median_px, res.p95_px) = median_p95(err);

  // The projector's pose re-solved with the stored intrinsics.
  const Pose T_new = solve_projector_pose(pts, stored.projector, T_camera_projector);
  res.projector_shift_m = translation_distance(T_new, T_camera_projector);
  res.projector_rotation_deg = rotation_distance(T_new, T_camera_projector) * 180.0 / M_PI;

  // The camera against the table.
  perception::TablePlaneFit plane;
  plane.ok = true;
  plane.plane_camera = stored.table_plane_camera;
  plane.T_camera_table = stored.T_table_camera.inverse();
  const perception::PlaneCheck pc = perception::check_table_plane(depth_to_points(depth, cam), plane);
  res.camera_moved = pc.moved;
  res.plane_tilt_deg = pc.tilt_deg;
  res.plane_offset_m = pc.offset_m;

  const bool off = res.median_px > cfg.max_median_px || res.projector_shift_m > cfg.max_shift_m ||
                   res.projector_rotation_deg > cfg.max_rotation_deg;
  res.projector_moved = off && !res.camera_moved;
  char buf[512];
  if (res.camera_moved) {
    std::snprintf(buf, sizeof buf,
                  "CAMERA_MOVED: the table plane no longer fits (%s; tilt %.2f deg, offset %.1f mm); the projector may have "
                  "moved too - calibrate again\n",
                  pc.reason.c_str(), pc.tilt_deg, 1000 * pc.offset_m);
    res.summary += buf;
  }
  if (res.projector_moved) {
    std::snprintf(buf, sizeof buf,
                  "PROJECTOR_MOVED: the stored model misses by %.2f px (median), the projector moved %.1f mm and %.2f deg "
                  "relative to the camera - calibrate again (or fix its mount)\n",
                  res.median_px, 1000 * res.projector_shift_m, res.projector_rotation_deg);
    res.summary += buf;
  }
  if (!off && !res.camera_moved) {
    std::snprintf(buf, sizeof buf, "OK: the stored calibration fits (median %.2f px, projector within %.1f mm and %.2f deg)\n",
                  res.median_px, 1000 * res.projector_shift_m, res.projector_rotation_deg);
    res.summary += buf;
  }
  res.ok = true;
  return res;
}

}  // namespace flowput::calibration
