#include "perception/scene_recognition.hpp"

#include <algorithm>
#include <chrono>

namespace flowput::perception {

namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

SceneSetup prepare_scene(const CloudFrame& frame, const SceneSetupConfig& cfg) {
  SceneSetup s;
  const float pixel = frame.pixel_at_median_depth;
  float sigma = cfg.noise_sigma_m.value_or(0.0f);
  if (cfg.T_camera_table) {
    s.T_camera_table = *cfg.T_camera_table;
    if (!cfg.noise_sigma_m) sigma = kKinectV2At95cm.noise_sigma_m;
  } else {
    // Fit, then widen the inlier band to 4.5 σ of what the fit measured and fit again: the
    // default band suits a Kinect v2 at 0.95 m, a noisier sensor needs a wider one.
    const PointSet pts = valid_points(frame);
    TablePlaneConfig tc = cfg.table;
    for (int pass = 0; pass < 2; ++pass) {
      s.plane = fit_table_plane(pts, tc);
      if (!s.plane.ok) break;
      const float measured = cfg.noise_sigma_m.value_or(s.plane.rms);
      tc.inlier_band = std::max(cfg.table.inlier_band, 4.5f * measured);
    }
    if (!s.plane.ok) {
      s.reason = "no table plane: " + s.plane.reason;
      return s;
    }
    s.T_camera_table = s.plane.T_camera_table;
    if (!cfg.noise_sigma_m) sigma = s.plane.rms;
  }
  s.scale.depth_m = frame.median_depth;
  s.scale.pixel_m = pixel;
  s.scale.noise_sigma_m = sigma;
  s.preprocess = scaled_preprocess_config(s.scale, cfg.preprocess);
  s.recognition = scaled_recognition_config(s.scale, cfg.recognition);
  s.top_view = scaled_top_view_config(s.scale, cfg.top_view);
  s.top_view.min_height = s.preprocess.height_threshold;
  s.refine_6dof = cfg.refine_6dof;
  s.refine_points = cfg.refine_points;
  s.ok = true;
  return s;
}

SceneRecognition recognize_scene(const CloudFrame& frame, const SceneSetup& setup, const ModelDatabase& db) {
  SceneRecognition out;
  auto t0 = std::chrono::steady_clock::now();
  out.pre = preprocess(frame.depth, frame.rays, setup.T_camera_table.inverse(), setup.preprocess);
  out.preprocess_ms = ms_since(t0);
  t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < out.pre.clusters.size(); ++i) {
    const Cluster& c = out.pre.clusters[i];
    if (c.touches_border) continue;
    SceneObject o;
    o.cluster = static_cast<int>(i);
    o.recognition = recognize(c.points_table, db, setup.recognition);
    if (o.recognition.found) {
      if (setup.refine_6dof) {
        std::vector<Eigen::Vector3f> pts;
        const size_t step = std::max<size_t>(1, c.points_table.size() / static_cast<size_t>(std::max(1, setup.refine_points)));
        for (size_t k = 0; k < c.points_table.size(); k += step) pts.push_back(c.points_table[k]);
        IcpConfig icp;
        icp.planar = false;
        icp.max_iterations_per_stage = 15;
        for (const float f : setup.recognition.fine_cutoffs) icp.cutoffs = {2 * f, f};
        o.refined = align_icp(pts, db.model(static_cast<size_t>(o.recognition.model)), o.recognition.T_table_object, icp);
        o.recognition.T_table_object = o.refined.T_table_object;
      }
      o.T_camera_object = setup.T_camera_table * o.recognition.T_table_object;
    }
    out.clusters.push_back(std::move(o));
  }
  out.recognition_ms = ms_since(t0);
  return out;
}

}  // namespace flowput::perception
