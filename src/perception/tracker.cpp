#include "perception/tracker.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/angles.hpp"
#include "perception/preprocess.hpp"
#include "perception/scene_pixels.hpp"

namespace flowput::perception {

namespace {

// Angle of the rotation R_b R_aᵀ about the table's z axis, wrapped to (−π, π].
float yaw_change(const Pose& a, const Pose& b) { return yaw_of(b.linear() * a.linear().transpose()); }

// Constant velocity and yaw rate: the rotation turns about the object's origin (its path point).
Pose predict(const TrackState& s, double dt) {
  Pose T = s.T_table_object_raw;
  const float t = static_cast<float>(dt);
  T.linear() = Eigen::AngleAxisf(s.yaw_rate * t, Eigen::Vector3f::UnitZ()).toRotationMatrix() * T.linear();
  T.translation() += s.velocity * t;
  return T;
}

// a + w (b − a) for poses: translation lerp, rotation slerp.
Pose blend(const Pose& a, const Pose& b, float w) {
  const Eigen::Quaternionf qa(a.linear()), qb(b.linear());
  Pose T = Pose::Identity();
  T.linear() = qa.slerp(w, qb).normalized().toRotationMatrix();
  T.translation() = a.translation() + w * (b.translation() - a.translation());
  return T;
}

// A grid over the rays of a virtual camera at the real camera's centre looking straight down:
// cell (u, v) holds the rays with (dx / −dz, dy / −dz) in it, depth is −dz. Along one ray, the
// nearer of two points hides the farther, which is all the visibility reasoning needs.
struct RayGrid {
  Eigen::Vector3f centre;
  float cell = 0.004f;
  float u0 = 0, v0 = 0;
  int nu = 0, nv = 0;

  bool project(const Eigen::Vector3f& p, int& index, float& depth) const {
    const Eigen::Vector3f d = p - centre;
    depth = -d.z();
    if (depth <= 1e-3f) return false;
    const int iu = static_cast<int>(std::floor((d.x() / depth - u0) / cell));
    const int iv = static_cast<int>(std::floor((d.y() / depth - v0) / cell));
    if (iu < 0 || iv < 0 || iu >= nu || iv >= nv) return false;
    index = iv * nu + iu;
    return true;
  }
};

// Every step-th point (all for step ≤ 1), spread evenly over the crop, which is in image order.
void strided(const std::vector<Eigen::Vector3f>& points, size_t step, std::vector<Eigen::Vector3f>& out) {
  out.clear();
  if (step <= 1) {
    out.assign(points.begin(), points.end());
    return;
  }
  for (size_t i = step / 2; i < points.size(); i += step) out.push_back(points[i]);
}

}  // namespace

float yaw_observability(float yaw_information, const IcpConfig& icp) {
  // The prior is planar only (IcpConfig); 6-DoF ICP (a held object) has no yaw information either.
  if (!icp.planar || !icp.use_prior || !(icp.prior_yaw_sigma > 0)) return 1.0f;
  const double info = std::max(0.0, static_cast<double>(yaw_information));
  const double prior = static_cast<double>(icp.noise_sigma) * icp.noise_sigma / (static_cast<double>(icp.prior_yaw_sigma) * icp.prior_yaw_sigma);
  return info + prior > 0 ? static_cast<float>(info / (info + prior)) : 1.0f;
}

float yaw_rate_gain(float yaw_information, const IcpConfig& icp, const TrackerConfig& cfg) {
  if (!cfg.yaw_rate_observability) return 1.0f;
  const float a = yaw_observability(yaw_information, icp);
  return a * a;
}

TrackState start_track(const Pose& T_table_object, double time_s) {
  TrackState s;
  s.T_table_object = T_table_object;
  s.T_table_object_raw = T_table_object;
  s.time_s = time_s;
  return s;
}

std::vector<Eigen::Vector3f> points_in_model_box(const std::vector<Eigen::Vector3f>& scene, const ObjectModel& model,
                                                 const Pose& T_table_object, float margin) {
  return points_in_box(scene, model.bounds(), T_table_object, margin);
}

Confidence confidence_of(const std::vector<Eigen::Vector3f>& scene, const ObjectModel& model, const Pose& T, float icp_rms,
                         const TrackerConfig& cfg) {
  Confidence c;
  const PointSet& cloud = model.tracking();
  const Eigen::Vector3f& cam = cfg.camera_position_table;

  // Model points the camera faces (normal towards the camera, not grazing: n·(c − p) > 0.15 |c − p|,
  // squared to spare the root), as (u, v, depth) on the grid's rays. Buffers reused between calls.
  thread_local std::vector<Eigen::Vector3f> facing;
  facing.clear();
  facing.reserve(cloud.size());
  // In the object frame (the camera moved there once): e = p − c' is d = p_table − c turned back,
  // so n·d, |d| need no transform per point, and d's rows only for the facing points.
  const Eigen::Matrix3f R = T.linear();
  const Eigen::Vector3f cam_object = R.transpose() * (cam - T.translation());
  const Eigen::Vector3f r0 = R.row(0).transpose(), r1 = R.row(1).transpose(), r2 = R.row(2).transpose();
  float umin = std::numeric_limits<float>::infinity(), vmin = umin, umax = -umin, vmax = -umin;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f e = cloud.points[i] - cam_object;
    const float nd = -cloud.normals[i].dot(e);
    if (nd <= 0 || nd * nd <= 0.0225f * e.squaredNorm()) continue;
    const float depth = -r2.dot(e);
    if (depth <= 1e-3f) continue;
    const float u = r0.dot(e) / depth, v = r1.dot(e) / depth;
    facing.emplace_back(u, v, depth);
    umin = std::min(umin, u);
    umax = std::max(umax, u);
    vmin = std::min(vmin, v);
    vmax = std::max(vmax, v);
  }
  if (facing.empty() || !(umin <= umax)) return c;

  RayGrid grid;
  grid.centre = cam;
  grid.cell = cfg.visibility_cell;
  grid.u0 = umin;
  grid.v0 = vmin;
  grid.nu = static_cast<int>((umax - umin) / grid.cell) + 1;
  grid.nv = static_cast<int>((vmax - vmin) / grid.cell) + 1;

  // Z-buffer of the model: the nearest facing point per cell (hides self-occluded surface).
  constexpr float kNone = std::numeric_limits<float>::infinity();
  thread_local std::vector<float> model_depth;
  model_depth.assign(static_cast<size_t>(grid.nu) * grid.nv, kNone);
  for (const auto& f : facing) {
    const int iu = static_cast<int>(std::floor((f.x() - grid.u0) / grid.cell));
    const int iv = static_cast<int>(std::floor((f.y() - grid.v0) / grid.cell));
    if (iu < 0 || iv < 0 || iu >= grid.nu || iv >= grid.nv) continue;
    float& m = model_depth[static_cast<size_t>(iv * grid.nu + iu)];
    m = std::min(m, f.z());
  }
  // What the scene shows in each model cell: at the model's range, in front of it, behind it.
  enum : std::uint8_t { kAt = 1, kFront = 2, kBehind = 4 };
  thread_local std::vector<std::uint8_t> seen;
  seen.assign(model_depth.size(), 0);
  // Only scene points on rays through the grid can fall in a cell: the grid's cone, tested with
  // multiplications (one cell of slack for rounding; project() decides exactly), rejects the
  // rest of the frame — most of it — without a division.
  const float cu0 = grid.u0 - grid.cell, cu1 = grid.u0 + static_cast<float>(grid.nu + 1) * grid.cell;
  const float cv0 = grid.v0 - grid.cell, cv1 = grid.v0 + static_cast<float>(grid.nv + 1) * grid.cell;
  auto look = [&](const Eigen::Vector3f& p) {
    const Eigen::Vector3f d = p - cam;
    const float dz = -d.z();
    if (d.x() < cu0 * dz || d.x() > cu1 * dz || d.y() < cv0 * dz || d.y() > cv1 * dz) return;
    int k = 0;
    float depth = 0;
    if (!grid.project(p, k, depth)) return;
    const float m = model_depth[static_cast<size_t>(k)];
    if (m == kNone) return;
    const float diff = depth - m;
    seen[static_cast<size_t>(k)] |= std::abs(diff) <= cfg.range_tolerance ? kAt : diff < 0 ? kFront : kBehind;
  };
  // The scene's points lie on their pixels' rays from the camera: those in the cone lie on the
  // pixels whose rays enter it (scene_pixels.hpp), and only those are looked at. The cells OR
  // together, so the order does not matter either.
  const ScenePixels* sp = cfg.scene_pixels;
  if (sp && sp->usable() && sp->points == &scene && sp->rays->camera_position_table() == cam) {
    const Eigen::Vector3f edges[4] = {{cu0, cv0, -1.0f}, {cu1, cv0, -1.0f}, {cu0, cv1, -1.0f}, {cu1, cv1, -1.0f}};
    sp->for_each_in(sp->rays->rect_of_cone(edges, 4), [&](size_t i) { look(scene[i]); });
  } else {
    for (const auto& p : scene) look(p);
  }
  int explained = 0, behind = 0, missing = 0;
  for (size_t k = 0; k < seen.size(); ++k) {
    if (model_depth[k] == kNone) continue;
    if (seen[k] & kAt)
      ++explained;
    else if (seen[k] & kFront)
      ++c.occluded_cells;  // a hand or an occluder in front: says nothing about the pose
    else if (seen[k] & kBehind)
      ++behind;  // the camera saw through where the model should be
    else
      ++missing;  // nothing above the table there (or no depth)
  }
  c.visible_cells = explained + behind + missing;
  if (c.visible_cells < cfg.min_visible_cells) return c;
  const float vis = static_cast<float>(c.visible_cells);
  c.explained = static_cast<float>(explained) / vis;
  // Seeing behind the surface is stronger evidence of a wrong pose than missing depth: it counts
  // twice.
  c.free_space = std::max(0.0f, 1.0f - 2.0f * static_cast<float>(behind) / vis);
  const float excess = icp_rms / cfg.noise_rms - 1.0f;
  c.residual = excess <= 0 ? 1.0f : std::exp(-excess * excess);
  c.value = c.explained * c.free_space * c.residual;
  return c;
}

Pose predicted_pose(const TrackState& state, double time_s) { return predict(state, std::max(0.0, time_s - state.time_s)); }

TrackResult track(const TrackState& prev, const std::vector<Eigen::Vector3f>& scene, const ObjectModel& model, double time_s,
                  const TrackerConfig& cfg) {
  return track(prev, scene, scene, model, time_s, cfg);
}

TrackResult track(const TrackState& prev, const std::vector<Eigen::Vector3f>& icp_scene, const std::vector<Eigen::Vector3f>& scene,
                  const ObjectModel& model, double time_s, const TrackerConfig& cfg) {
  TrackResult res;
  const double dt = std::max(0.0, time_s - prev.time_s);
  res.T_table_predicted = predict(prev, std::min(dt, static_cast<double>(cfg.max_extrapolation_s)));

  thread_local std::vector<Eigen::Vector3f> cropped;
  if (!cfg.icp_points_in_box) cropped = points_in_model_box(icp_scene, model, res.T_table_predicted, cfg.box_margin);
  const std::vector<Eigen::Vector3f>& box = cfg.icp_points_in_box ? icp_scene : cropped;
  res.box_points = static_cast<int>(box.size());

  // Coarse stages on a subsample, the last stage on every point of the crop.
  IcpConfig icp;
  icp.planar = cfg.planar;
  icp.max_iterations_per_stage = cfg.max_iterations_per_stage;
  icp.use_prior = cfg.motion_prior;
  icp.T_prior = res.T_table_predicted;
  const float frames = std::max(1.0f, static_cast<float>(dt) / std::max(1e-3f, cfg.prior_frame_period));
  icp.prior_yaw_sigma = cfg.prior_yaw_sigma * frames;
  icp.prior_translation_sigma = cfg.prior_translation_sigma * frames;
  icp.noise_sigma = cfg.prior_noise_sigma;
  // Not set here (docs/PERCEPTION.md, "Tracking (ICP)"): icp.grid_correspondences (the cell's
  // sample alone) failed five accuracy tests by small margins. The rotation converges by the rim
  // (TrackerConfig::coarse_converged_rim, fine_converged_rim). The correspondences are
  // ObjectModel::nearest_fast's, exact within 5 mm of the surface.
  Pose T = res.T_table_predicted;
  if (cfg.cutoffs.size() > 1) {
    const size_t cap = static_cast<size_t>(std::max(1, cfg.max_coarse_points));
    thread_local std::vector<Eigen::Vector3f> coarse;
    strided(box, std::max(static_cast<size_t>(std::max(1, cfg.coarse_subsample)), (box.size() + cap - 1) / cap), coarse);
    icp.cutoffs.assign(cfg.cutoffs.begin(), cfg.cutoffs.end() - 1);
    icp.final_statistics = false;  // only the pose is used: no pass of look-ups for statistics
    icp.converged_rim = cfg.coarse_converged_rim;
    T = align_icp(coarse, model, T, icp).T_table_object;
    icp.final_statistics = true;
  }
  icp.converged_rim = cfg.fine_converged_rim;
  icp.cutoffs = {cfg.cutoffs.empty() ? 0.025f : cfg.cutoffs.back()};
  icp.tukey_scale = cfg.tukey_scale;
  const size_t fine_cap = static_cast<size_t>(std::max(1, cfg.max_fine_points));
  thread_local std::vector<Eigen::Vector3f> fine;
  strided(box, (box.size() + fine_cap - 1) / fine_cap, fine);
  res.icp = align_icp(fine, model, T, icp);
  const Eigen::Vector3f extent = model.bounds().size();
  if (cfg.planar && std::max(extent.x(), extent.y()) < cfg.small_object_size) {
    icp.point_to_point_last = true;
    res.icp = align_icp(fine, model, res.icp.T_table_object, icp);
  }
  // The confidence sees the whole scene: an occluder above the box still hides the model.
  // The residual term rates the closest 90 % of the inliers (IcpResult::inlier_rms_trimmed): with 80 %
  // of an object hidden, the flying pixels along the occluder's rim alone doubled the plain RMS.
  res.confidence = confidence_of(scene, model, res.icp.T_table_object, res.icp.inlier_rms_trimmed, cfg);

  TrackState& s = res.state;
  s = prev;
  s.time_s = time_s;
  s.confidence = res.confidence.value;
  if (res.icp.inliers < 6 || res.confidence.value < cfg.min_confidence) {
    res.reason = res.icp.inliers < 6 ? "too few scene points near the model (" + std::to_string(res.box_points) + " in its box)"
                 : res.confidence.visible_cells < cfg.min_visible_cells
                     ? "too little of the model visible (" + std::to_string(res.confidence.visible_cells) + " cells)"
                     : "alignment rejected: confidence " + std::to_string(res.confidence.value);
    // Coast on the prediction; the velocity stays.
    s.T_table_object_raw = res.T_table_predicted;
    s.T_table_object = res.T_table_predicted;
    s.frames_lost = prev.frames_lost + 1;
    res.lost = s.frames_lost >= cfg.frames_to_lose;
    return res;
  }
  s.frames_lost = 0;
  const Pose& raw = res.icp.T_table_object;
  s.T_table_object_raw = raw;

  if (dt > 0) {
    const float g = cfg.velocity_gain;
    const Eigen::Vector3f v = (raw.translation() - prev.T_table_object_raw.translation()) / static_cast<float>(dt);
    s.velocity = g * v + (1 - g) * prev.velocity;
    // The yaw rate learns from this frame's yaw innovation (ICP's yaw minus the predicted one) by
    // g × α², α the share of that innovation the points carried against the motion prior
    // (TrackerConfig::yaw_rate_observability): an alpha-beta filter whose beta follows its alpha.
    const float innovation = yaw_change(res.T_table_predicted, raw);
    s.yaw_rate = prev.yaw_rate + g * yaw_rate_gain(res.icp.yaw_information, icp, cfg) * innovation / static_cast<float>(dt);
  }
  // Movement detection (§4.3): smoothing only at rest, so the pose is steady there and does not
  // lag behind a moving object.
  // Rotations count by the distance they move the footprint's rim: ICP's yaw noise grows as the
  // object shrinks (a 5 cm box jitters by degrees at rest), the motion of its surface does not.
  const Eigen::Vector3f size = model.bounds().size();
  const float rim = std::max(0.01f, 0.5f * std::max(size.x(), size.y()));
  const bool jumped = translation_distance(raw, prev.T_table_object) > cfg.moving_jump ||
                      rotation_distance(raw, prev.T_table_object) * rim > cfg.moving_jump;
  s.moving = jumped || s.velocity.norm() > cfg.moving_speed || std::abs(s.yaw_rate) * rim > cfg.moving_speed;
  s.T_table_object = s.moving ? raw : blend(prev.T_table_object, raw, cfg.rest_smoothing);
  return res;
}

}  // namespace flowput::perception
