#include "perception/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <utility>

#include "core/depth_cloud.hpp"
#include "perception/surface_distance.hpp"
#include "perception/table_relative.hpp"

namespace flowput::perception {

const char* to_string(TrackStatus s) {
  switch (s) {
    case TrackStatus::recognised: return "recognised";
    case TrackStatus::tracked: return "tracked";
    case TrackStatus::lost: return "lost";
  }
  return "?";
}

// Which of a frame's above-table points are a body's (of a cluster touching the image border):
// looked up through the point's cluster, so that no per-point flag is written for the frame.
struct BodyPoints {
  const std::vector<std::int32_t>* cluster = nullptr;  // PreprocessResult::above_cluster
  std::vector<std::uint8_t> body;                     // per cluster: 1 when it touches the border
  bool operator()(size_t i) const {
    if (i >= cluster->size()) return false;
    const std::int32_t k = (*cluster)[i];
    return k >= 0 && body[static_cast<size_t>(k)];
  }
};

namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
Eigen::Vector3f centre_of(const Cluster& c) { return c.bounds_table.center(); }

// Whether at least `need` of the cluster's points lie in the model's box (grown by `margin`) at
// T_table_object: the count points_in_model_box would give, without building the list and
// stopping as soon as the answer is known. Most clusters are nowhere near most tracks: the
// cluster's bounds against the box's table-frame bounds settle them without a point.
bool box_holds(const Cluster& c, const ObjectModel& model, const Pose& T_table_object, float margin, size_t need) {
  if (need == 0) return true;
  const Aabb& box = model.bounds();
  if (!box.valid() || c.points_table.size() < need) return false;
  const Eigen::Vector3f lo = box.min.array() - margin, hi = box.max.array() + margin;
  Aabb outer;
  for (int k = 0; k < 8; ++k)
    outer.extend(T_table_object * Eigen::Vector3f(k & 1 ? hi.x() : lo.x(), k & 2 ? hi.y() : lo.y(), k & 4 ? hi.z() : lo.z()));
  const Aabb& cb = c.bounds_table;
  if (cb.valid() && ((cb.max.array() < outer.min.array()).any() || (cb.min.array() > outer.max.array()).any())) return false;
  const Pose T_object_table = T_table_object.inverse();
  size_t inside = 0, left = c.points_table.size();
  for (const auto& p : c.points_table) {
    --left;
    if ((p.array() < outer.min.array()).any() || (p.array() > outer.max.array()).any()) {
      if (inside + left < need) return false;
      continue;
    }
    const Eigen::Vector3f q = T_object_table * p;
    if ((q.array() >= lo.array()).all() && (q.array() <= hi.array()).all()) {
      if (++inside >= need) return true;
    } else if (inside + left < need) {
      return false;
    }
  }
  return false;
}

// The scene for one object's ICP: the points in its predicted box (grown by `margin`: the crop
// track() takes with the same pose and margin, so the result is the same as handing it every
// point), less the body points there farther than `tolerance` from its model surface
// (point-to-plane at the nearest sample when that is within 4 mm, else point-to-point). Only the
// pixels under the box are visited (scene_pixels.hpp: the same points in the same order as a pass
// over the frame). Returns whether any body point is in the crop (whether a hand is at the
// object: a second pass over the frame saved).
bool without_loose_body_points(const ScenePixels& scene, const BodyPoints& in_body, const ObjectModel& model,
                               const Pose& T_table_object, float margin, float tolerance, std::vector<Eigen::Vector3f>& out) {
  out.clear();
  const PosedBoxTest box(model.bounds(), T_table_object, margin);  // points_in_box's two tests
  if (!box.valid) return false;
  bool body = false;
  const std::vector<Eigen::Vector3f>& points = *scene.points;
  // A body point farther than this from the model's box is farther than kTangentPlaneReach from
  // every tracking sample (they lie on the mesh's triangles, inside its bounds), so its surface
  // distance is the point-to-point one to its nearest sample, above `tolerance` too: left out
  // without the look-up (a hand reaching into the crop, the box + 2 cm, before it touches; on
  // cluttered_table, whose hands touch, ≈ 1 % of the body points). 0.1 mm of slack: the float
  // rounding of either distance is ≈ 1e-9 m.
  const float settled = std::max(tolerance, kTangentPlaneReach) + 1e-4f;
  auto visit = [&](size_t i) {
    const Eigen::Vector3f& p = points[i];
    Eigen::Vector3f q;  // p in the object frame
    if (!box.contains(p, q)) return;  // outside the crop
    if (!in_body(i)) {
      out.push_back(p);
      return;
    }
    body = true;
    if (box.farther_than(q, settled)) return;
    const NearestResult nr = model.nearest_fast(q);
    if (nr.index >= 0 && surface_distance(model, q, nr) <= tolerance) out.push_back(p);
  };
  if (scene.usable())
    scene.for_each_in(scene.rays->rect_of_box(model.bounds(), T_table_object, margin), visit);
  else
    for (size_t i = 0; i < points.size(); ++i) visit(i);
  return body;
}

constexpr float kDegToRad = static_cast<float>(M_PI / 180);

// How far a pose is off the table: the height of its origin (the model's bottom centre: models
// rest on z = 0 in their own frame) and the angle between its z axis and the table's.
std::pair<float, float> off_table(const Pose& T_table_object) {
  const float tilt = std::acos(std::clamp(T_table_object.linear()(2, 2), -1.0f, 1.0f));
  return {T_table_object.translation().z(), tilt};
}

}  // namespace

// The 6-DoF alignment of a tracked object that a hand may have lifted: first on its whole box at
// the prediction (the hand included: the coarse-to-fine cut-offs reach the lifted surface, the
// last keeps most of the hand out), then again on the points the model explains at that pose
// (PipelineConfig::body_exclude_distance) so that the fingers around it do not pull it. Accepted
// when the result is confident and off the table by held_lift or held_tilt_deg.
std::optional<TrackResult> Perception::lifted_alignment(const TrackState& state, const ScenePixels& scene,
                                                        const BodyPoints& in_body, const ObjectModel& model,
                                                        double time_s) const {
  TrackerConfig six = cfg_.tracker;
  six.planar = false;
  six.scene_pixels = &scene;
  const std::vector<Eigen::Vector3f>& points = *scene.points;
  std::vector<Eigen::Vector3f> crop;  // track()'s crop at the prediction, from the pixels under the box
  points_in_box(scene, model.bounds(), predicted_pose(state, time_s), six.box_margin, crop);
  TrackResult first = track(state, crop, points, model, time_s, six);
  if (!first.reason.empty()) return std::nullopt;
  // Refine from the first result on the points the model explains there.
  std::vector<Eigen::Vector3f> explained;
  without_loose_body_points(scene, in_body, model, first.icp.T_table_object, six.box_margin, cfg_.body_exclude_distance * 2, explained);
  TrackState from = state;
  from.T_table_object_raw = first.icp.T_table_object;
  from.velocity = Eigen::Vector3f::Zero();
  from.yaw_rate = 0;
  from.time_s = time_s;
  six.cutoffs = {six.cutoffs.empty() ? 0.01f : six.cutoffs.back()};
  TrackResult refined = track(from, explained, points, model, time_s, six);
  if (!refined.reason.empty()) return std::nullopt;
  const auto [lift, tilt] = off_table(refined.icp.T_table_object);
  if (lift < cfg_.held_lift && tilt < cfg_.held_tilt_deg * kDegToRad) return std::nullopt;
  // The state continues the old track (velocity from the last accepted pose to this one).
  refined.state = first.state;
  refined.state.T_table_object_raw = refined.state.T_table_object = refined.icp.T_table_object;
  refined.state.moving = true;
  refined.state.confidence = refined.confidence.value;
  return refined;
}

Perception::Perception(const ModelDatabase& db, const CameraModel& camera, const Pose& T_table_camera, PipelineConfig cfg)
    : Perception(db, camera, std::move(cfg)) {
  set_table_pose(T_table_camera);
}

Perception::Perception(const ModelDatabase& db, const CameraModel& camera, PipelineConfig cfg)
    : db_(db),
      rays_(pixel_rays(camera)),
      T_table_camera_(Pose::Identity()),
      camera_(camera),
      cfg_(std::move(cfg)),
      table_(camera, cfg_.table_model) {
  // The models' distance grids now, not when the first object is put down (frame 0 of
  // cluttered_table spent 92 % of its recognition building them).
  db_.warm_up();
  measure_models();
}

// The largest footprint and the lowest height over the database's models (turned_away's
// measures); again whenever models were added (a server registers them while it runs).
void Perception::measure_models() {
  if (measured_models_ == db_.size()) return;
  largest_footprint_ = 0, lowest_height_ = 0;
  for (size_t k = 0; k < db_.size(); ++k) {
    const Eigen::Vector3f size = db_.model(k).bounds().size();
    largest_footprint_ = std::max(largest_footprint_, std::hypot(size.x(), size.y()));
    lowest_height_ = k == 0 ? size.z() : std::min(lowest_height_, size.z());
  }
  measured_models_ = db_.size();
}

// What follows the table pose: the rays' bounds in the table frame, and the camera's position
// there for the tracker's confidence (it follows the camera's rays).
void Perception::set_table_pose(const Pose& T_table_camera) {
  T_table_camera_ = T_table_camera;
  table_pose_ = T_table_camera;
  ray_bounds_ = RayBounds(rays_, table_.camera().width, table_.camera().height, T_table_camera);
  cfg_.tracker.camera_position_table = T_table_camera.translation();
}

// Poses found above the table under the objects, reported in the plane's frame: each raised by
// the table model's height under the centre of its model's footprint.
void Perception::poses_onto_plane(FrameResult& out) const {
  const TableUnder under{table_.heights(), &table_};
  const Pose T_camera_table = T_table_camera_.inverse();
  for (TrackedObject& o : out.objects) {
    const Aabb& b = db_.model(static_cast<size_t>(o.model)).bounds();
    const Eigen::Vector3f foot = o.T_table_object * Eigen::Vector3f(b.center().x(), b.center().y(), 0);
    o.table_height = table_height_under(foot, camera_, T_camera_table, under);
    o.T_table_object.translation().z() += o.table_height;
  }
}

// Giant or table-like (PipelineConfig::giant_factor, table_like_height, max_body_share): what a
// table that leaked into the clusters looks like; no model can be recognised in it.
bool Perception::turned_away(const Cluster& c, size_t image_pixels) {
  measure_models();
  if (c.touches_border)  // an arm reaches far from the border; only a body over much of the image is the table
    return static_cast<float>(c.pixels.size()) > cfg_.max_body_share * static_cast<float>(image_pixels);
  if (db_.size() == 0 || !c.bounds_table.valid()) return false;
  const Eigen::Vector3f size = c.bounds_table.size();
  if (std::hypot(size.x(), size.y()) > cfg_.giant_factor * largest_footprint_ + cfg_.giant_margin) return true;
  return c.bounds_table.max.z() < cfg_.table_like_height * lowest_height_;
}

bool Perception::claimed(const Cluster& c) const { return claiming_track(c) >= 0; }

int Perception::claiming_track(const Cluster& c) const {
  // inside ≥ claim_share · n, as a count: the smallest integer at or above the share.
  const size_t need = static_cast<size_t>(std::ceil(cfg_.claim_share * static_cast<float>(c.points_table.size())));
  for (size_t i = 0; i < tracks_.size(); ++i)
    if (box_holds(c, db_.model(static_cast<size_t>(tracks_[i].model)), tracks_[i].state.T_table_object, cfg_.claim_margin, need))
      return static_cast<int>(i);
  return -1;
}

// The yaw σ (radians) one frame's points give the recognised object: the yaw information of the
// tracker's last ICP stage (planar, its finest cut-off and kernel) on the cluster at the
// recognised pose, as the tracker will see it, σ = prior_noise_sigma / √I. 0 for a rotationally
// symmetric model (no yaw to fix); infinite when the points say nothing about it.
float Perception::yaw_sigma(const Cluster& c, const RecognitionResult& rec) const {
  if (rec.symmetric || db_.rotationally_symmetric(static_cast<size_t>(rec.model))) return 0;
  IcpConfig icp;
  icp.planar = true;
  icp.cutoffs = {cfg_.tracker.cutoffs.empty() ? 0.01f : cfg_.tracker.cutoffs.back()};
  icp.tukey_scale = cfg_.tracker.tukey_scale;
  icp.max_iterations_per_stage = 1;
  const float info = align_icp(c.points_table, db_.model(static_cast<size_t>(rec.model)), rec.T_table_object, icp).yaw_information;
  if (!(info > 0)) return std::numeric_limits<float>::infinity();
  return cfg_.tracker.prior_noise_sigma / std::sqrt(info);
}

// Planar point-to-plane ICP of `points` (table frame) from T with the tracker's last stage (its
// cut-off and kernel, no prior), up to 30 iterations: the pose all those points fix.
Pose Perception::planar_fit(const std::vector<Eigen::Vector3f>& points, const ObjectModel& model, const Pose& T) const {
  IcpConfig icp;
  icp.planar = true;
  icp.cutoffs = {cfg_.tracker.cutoffs.empty() ? 0.01f : cfg_.tracker.cutoffs.back()};
  icp.tukey_scale = cfg_.tracker.tukey_scale;
  icp.max_iterations_per_stage = 30;
  return align_icp(points, model, T, icp).T_table_object;
}

namespace {
// A tentative track's cluster in this frame, into its object frame at this frame's pose.
template <class Track>
void remember_cluster(Track& t, const Cluster& c, double time_s) {
  // The reported pose: smoothed at rest, where the raw ICP pose of a 3 cm box jitters by ±2 mm.
  const Pose T_object_table = t.state.T_table_object.inverse();
  for (const auto& p : c.points_table) t.seen_object.push_back(T_object_table * p);
  if (t.last_seen_s != time_s) ++t.seen_frames, t.last_seen_s = time_s;
}
}  // namespace

// Tentative tracks seen in confirm_frames frames: their frames' points, put at the current pose,
// recognised as one cluster (every candidate yaw scored over all of them), then fitted jointly by
// planar ICP. The same model near the track: reported at that pose; anything else: the one-frame
// model at the jointly fitted tracked pose. Not seen in confirm_frames frames within
// confirm_max_frames: dropped (never reported), and the cluster goes to recognition again.
void Perception::confirm_tentative(double time_s, FrameResult& out) {
  for (size_t i = 0; i < tracks_.size();) {
    Track& t = tracks_[i];
    if (!t.tentative) {
      ++i;
      continue;
    }
    bool drop = t.age >= cfg_.confirm_max_frames;
    if (!drop && t.seen_frames >= cfg_.confirm_frames && t.last_seen_s == time_s) {
      const Pose& T_now = t.state.T_table_object;
      std::vector<Eigen::Vector3f> merged;
      merged.reserve(t.seen_object.size());
      // Only points within 4 mm of the model's box in its frame: each frame's stray flying
      // pixels, put together, widened a 3 cm box's footprint to 4.9 cm (past recognition's gate).
      const Aabb& b = db_.model(static_cast<size_t>(t.model)).bounds();
      for (const auto& q : t.seen_object)
        if ((q.array() >= b.min.array() - 0.004f).all() && (q.array() <= b.max.array() + 0.004f).all()) merged.push_back(T_now * q);
      ++out.recognition_attempts;
      // All the frames' points in the point-to-point refinement and the yaw discrimination (their
      // caps are per frame's cluster).
      RecognitionConfig rc = cfg_.recognition;
      rc.refine_points *= t.seen_frames;
      rc.discriminate_points *= t.seen_frames;
      RecognitionResult rec = recognize(merged, db_, rc);
      // Then the joint fit itself: planar point-to-plane ICP on every frame's points from
      // recognition's pose. Recognition settles which yaw (the half-turn scored over all frames);
      // its point-to-point refinement stops on the blob's outline several degrees off (measured,
      // 8 trials, K = 8: 4 of 8 within 5° without this, 8 of 8 with it).
      if (rec.found) rec.T_table_object = planar_fit(merged, db_.model(static_cast<size_t>(rec.model)), rec.T_table_object);
      if (!(rec.found && rec.model == t.model && translation_distance(rec.T_table_object, T_now) <= cfg_.confirm_distance)) {
        // The joint recognition did not confirm it (in the placements sweep's scenes 6 of 120
        // objects were then never reported within 20 frames): the model that one frame accepted
        // stays, at its tracked yaw, and gets the joint ICP fit of all the frames' points.
        rec = RecognitionResult{};
        rec.found = true;
        rec.model = t.model;
        rec.ambiguous = t.ambiguous;
        rec.T_table_object = planar_fit(merged, db_.model(static_cast<size_t>(t.model)), T_now);
      }
      if (rec.found && rec.model == t.model && translation_distance(rec.T_table_object, T_now) <= cfg_.confirm_distance) {
        t.tentative = false;
        std::vector<Eigen::Vector3f>().swap(t.seen_object);
        t.id = reuse_lost_id(rec.model, rec.T_table_object, time_s);
        t.ambiguous = rec.ambiguous;
        t.state.T_table_object = t.state.T_table_object_raw = rec.T_table_object;
        out.objects.push_back({t.id, t.model, db_.model(static_cast<size_t>(t.model)).name(), TrackStatus::recognised, rec.T_table_object,
                               t.state.confidence, t.state.moving, t.ambiguous});
      } else {
        drop = true;
      }
    }
    if (drop)
      tracks_.erase(tracks_.begin() + static_cast<std::ptrdiff_t>(i));
    else
      ++i;
  }
}

int Perception::reuse_lost_id(int model, const Pose& T, double time_s) {
  int best = -1;
  float best_d = cfg_.reacquire_radius;
  for (size_t i = 0; i < lost_.size(); ++i)
    if (lost_[i].model == model && time_s - lost_[i].time_s <= cfg_.forget_lost_after_s) {
      const float d = translation_distance(lost_[i].T_table_object, T);
      if (d < best_d) best_d = d, best = static_cast<int>(i);
    }
  if (best < 0) return next_id_++;
  const int id = lost_[static_cast<size_t>(best)].id;
  lost_.erase(lost_.begin() + best);
  return id;
}

// A body with points in a tracked object's box holds (or touches) that object: not searched.
bool Perception::holds_track(const Cluster& body) const {
  for (const Track& t : tracks_)
    if (box_holds(body, db_.model(static_cast<size_t>(t.model)), t.state.T_table_object, cfg_.claim_margin,
                  static_cast<size_t>(std::max(0, cfg_.preprocess.min_cluster_points))))
      return true;
  return false;
}

// A known object in a body (body_split.hpp): confirmed by held_confirmations finds in a row, it
// becomes a track, held (6 DoF), moving at the velocity between the last two finds. Returns
// whether the search ran.
bool Perception::find_held(const Cluster& body, int width, int height, double time_s, FrameResult& out) {
  if (static_cast<int>(body.points_table.size()) < cfg_.body_split.min_body_points || holds_track(body)) return false;
  const BodySplitResult r = find_object_in_body(body, width, height, cfg_.preprocess.border_margin_px, db_, cfg_.tracker, cfg_.body_split);
  if (!r.found) return true;
  HeldCandidate* last = nullptr;
  for (HeldCandidate& h : held_candidates_)
    if (h.model == r.model && translation_distance(h.T_table_object, r.T_table_object) <=
                                  cfg_.held_confirm_distance + cfg_.held_confirm_speed * static_cast<float>(time_s - h.time_s))
      last = &h;
  if (!last) {
    held_candidates_.push_back({r.model, r.T_table_object, time_s, 0});
    last = &held_candidates_.back();
  }
  const Eigen::Vector3f velocity = time_s > last->time_s ? Eigen::Vector3f((r.T_table_object.translation() - last->T_table_object.translation()) /
                                                                          static_cast<float>(time_s - last->time_s))
                                                         : Eigen::Vector3f::Zero();
  last->T_table_object = r.T_table_object, last->time_s = time_s;
  if (++last->finds < cfg_.held_confirmations) return true;
  held_candidates_.erase(held_candidates_.begin() + (last - held_candidates_.data()));
  Track t{reuse_lost_id(r.model, r.T_table_object, time_s), r.model, start_track(r.T_table_object, time_s), false, true, false, 0, 0, -1, {}};
  t.state.velocity = velocity;
  t.state.moving = true;
  t.state.confidence = r.confidence.value;
  tracks_.push_back(t);
  out.objects.push_back({t.id, t.model, db_.model(static_cast<size_t>(t.model)).name(), TrackStatus::recognised, r.T_table_object,
                         r.confidence.value, true, false, true});
  return true;
}

FrameResult Perception::process(const DepthImage& depth, double time_s) {
  const auto t_frame = std::chrono::steady_clock::now();
  FrameResult out;
  out.time_s = time_s;

  // 1. Preprocess (§4.1.2–4.1.3): height, table removal, isolated points, clusters.
  auto t0 = std::chrono::steady_clock::now();
  // Without the per-pixel images: nothing below reads them (in_body uses above_cluster).
  PreprocessConfig pre_cfg = cfg_.preprocess;
  pre_cfg.images = false;
  // rays_ is const and passed every frame: preprocess's copy of it need not be compared with it
  // (PreprocessScratch::fixed_rays; set here, not in the constructor, so that a copy of this
  // Perception names its own).
  scratch_.fixed_rays = &rays_;
  // The table (table_model.hpp): learned in the first frames and followed; the pose refined onto it.
  std::span<const float> table_height;
  if (cfg_.table_model.enabled) {
    std::optional<Pose> pose = table_pose_;
    out.table = table_.observe(depth, pose);
    if (pose && (!table_pose_ || pose->matrix() != table_pose_->matrix())) set_table_pose(*pose);
    if (out.table.ok) table_height = table_.heights();
  } else if (table_pose_) {
    out.table.state = TableState::ready;
    out.table.ok = true;
  }
  if (!table_pose_) {  // no table known (the model says why): nothing stands on anything yet
    if (out.table.message.empty()) out.table.message = "no table pose given and the table model is disabled";
    out.timings.preprocess_ms = ms_since(t0);
    out.timings.total_ms = ms_since(t_frame);
    return out;
  }
  PreprocessResult pre = preprocess(depth, rays_, T_table_camera_, pre_cfg, scratch_, table_height);
  // Recognised and tracked above the table under them once the model is learned (while learning
  // it changes every frame, and points a tentative track keeps over frames would not agree).
  const bool above_model = cfg_.points_above_table_model && out.table.state == TableState::ready && !table_height.empty();
  if (above_model) points_above_table(pre, TableUnder{table_height, &table_});
  // The table is followed wherever nothing stood above it this frame (no cluster, track or body).
  if (cfg_.table_model.enabled) table_.update(depth, scratch_.above);
  out.timings.preprocess_ms = ms_since(t0);
  out.clusters = static_cast<int>(pre.clusters.size());

  // 2. Track every known object from its last pose (§4.3); a lost one keeps its id for later.
  t0 = std::chrono::steady_clock::now();
  std::vector<Track> kept;
  // Which surviving points are a body's (cfg_.body_exclude_distance).
  BodyPoints in_body{&pre.above_cluster, {}};
  const bool bodies = cfg_.body_exclude_distance > 0 && !tracks_.empty() &&
                      std::any_of(pre.clusters.begin(), pre.clusters.end(), [](const Cluster& c) { return c.touches_border; });
  if (bodies)
    for (const Cluster& c : pre.clusters) in_body.body.push_back(c.touches_border);
  // Each track's passes visit the pixels under its box (scene_pixels.hpp), not the whole frame.
  const ScenePixels scene{&pre.above_points_table, &pre.above_pixels, &ray_bounds_};
  std::vector<Eigen::Vector3f>& icp_scene = icp_scene_;  // refilled per track; its capacity kept between frames
  for (Track& t : tracks_) {
    const ObjectModel& model = db_.model(static_cast<size_t>(t.model));
    const Pose T_predicted = predicted_pose(t.state, time_s);
    bool body_in_crop = false;  // a body point in the ICP crop at the predicted pose
    if (!bodies) {
      // track()'s own crop (the same pose and margin: the same points, in the same order).
      points_in_box(scene, model.bounds(), T_predicted, cfg_.tracker.box_margin, icp_scene);
    } else {
      const Eigen::Vector3f size = model.bounds().size();
      const float speed = t.state.velocity.norm() + std::abs(t.state.yaw_rate) * 0.5f * std::max(size.x(), size.y());
      const float tolerance = cfg_.body_exclude_distance + speed * static_cast<float>(std::max(0.0, time_s - t.state.time_s));
      body_in_crop = without_loose_body_points(scene, in_body, model, T_predicted, cfg_.tracker.box_margin, tolerance, icp_scene);
    }
    TrackerConfig tracker_cfg = cfg_.tracker;
    tracker_cfg.planar = !t.held;
    tracker_cfg.scene_pixels = &scene;
    tracker_cfg.icp_points_in_box = true;  // icp_scene is the box's crop at T_predicted (above)
    TrackResult r = track(t.state, icp_scene, pre.above_points_table, model, time_s, tracker_cfg);
    if (!t.held && body_in_crop &&
        (!r.reason.empty() || r.icp.inlier_rms > cfg_.held_refit_rms * cfg_.tracker.noise_rms)) {
      // A hand at the object and a poor table-bound fit: has it been lifted? (PipelineConfig::held_lift)
      if (std::optional<TrackResult> lifted = lifted_alignment(t.state, scene, in_body, model, time_s); lifted) {
        r = std::move(*lifted);
        t.held = true;
      }
    } else if (t.held && r.reason.empty() && off_table(r.state.T_table_object_raw).first < cfg_.rest_lift &&
               off_table(r.state.T_table_object_raw).second < cfg_.rest_tilt_deg * kDegToRad) {
      // Put down: back onto the table, upright, and tracked in 3 DoF again.
      t.held = false;
      const Pose& raw = r.state.T_table_object_raw;
      const float yaw = std::atan2(raw.linear()(1, 0), raw.linear()(0, 0));
      r.state.T_table_object_raw = r.state.T_table_object = planar_pose(raw.translation().x(), raw.translation().y(), 0, yaw);
      r.state.velocity.z() = 0;
    }
    TrackedObject o{t.id, t.model, db_.model(static_cast<size_t>(t.model)).name(), r.lost ? TrackStatus::lost : TrackStatus::tracked,
                    r.state.T_table_object, r.confidence.value, r.state.moving, t.ambiguous, t.held && !r.lost};
    if (!t.tentative) out.objects.push_back(o);  // a tentative track is not reported (PipelineConfig::confirm_frames)
    if (r.lost) {
      t.held = false;
      if (!t.tentative) lost_.push_back({t.id, t.model, r.state.T_table_object_raw, time_s});
    } else {
      t.state = r.state;
      if (t.tentative) ++t.age;
      kept.push_back(std::move(t));
    }
  }
  tracks_ = std::move(kept);
  out.timings.tracking_ms = ms_since(t0);

  // 3. Clusters touching the border are bodies; the others, unless a tracked object claims them,
  //    go to recognition (§4.2).
  t0 = std::chrono::steady_clock::now();
  rejected_.erase(std::remove_if(rejected_.begin(), rejected_.end(),
                                 [&](const Rejected& r) { return time_s - r.time_s > cfg_.retry_rejected_after_s; }),
                  rejected_.end());
  // Objects carried in by a hand (PipelineConfig::body_split), searched every few frames.
  held_candidates_.erase(std::remove_if(held_candidates_.begin(), held_candidates_.end(),
                                        [&](const HeldCandidate& h) { return time_s - h.time_s > 2.5 * cfg_.body_split.every_frames * cfg_.tracker.prior_frame_period; }),
                         held_candidates_.end());
  const bool split_due = cfg_.body_split.enabled && db_.size() > 0 && ++frames_since_split_ >= cfg_.body_split.every_frames;
  const size_t image_pixels = depth.size();
  int budget_points_spent = 0;  // points handed to recognition this frame (PipelineConfig::recognition_budget_points)
  for (Cluster& c : pre.clusters) {
    if (turned_away(c, image_pixels)) {  // the table leaked into it: not recognised, not a body
      ++out.turned_away;
      continue;
    }
    if (c.touches_border) {
      if (split_due && find_held(c, depth.width, depth.height, time_s, out)) frames_since_split_ = 0;
      out.bodies.push_back(std::move(c));
      continue;
    }
    if (const int k = claiming_track(c); k >= 0) {
      if (tracks_[static_cast<size_t>(k)].tentative) remember_cluster(tracks_[static_cast<size_t>(k)], c, time_s);
      continue;
    }
    const Eigen::Vector3f centre = centre_of(c);
    const int n = static_cast<int>(c.points_table.size());
    const bool recently_rejected = std::any_of(rejected_.begin(), rejected_.end(), [&](const Rejected& r) {
      return (r.centre - centre).norm() < 0.01f && std::abs(r.points - n) < n / 5;
    });
    if (recently_rejected) continue;
    if ((cfg_.recognition_budget_points > 0 && budget_points_spent >= cfg_.recognition_budget_points) ||
        (cfg_.recognition_budget_ms > 0 && budget_points_spent > 0 && ms_since(t0) > cfg_.recognition_budget_ms)) {
      ++out.deferred;  // tried in the next frames
      continue;
    }
    budget_points_spent += n;
    ++out.recognition_attempts;
    // With the frame: coverage does not count what something nearer hides (RecognitionConfig::occlusion).
    const DepthView view{&depth, &camera_, T_table_camera_.inverse()};
    const RecognitionResult rec = recognize(c.points_table, db_, cfg_.recognition, &view);
    if (!rec.found) {
      // Only a rejection that cost candidate poses waits retry_rejected_after_s: a cluster the
      // footprint gate turned away cost its footprint alone, and one frame's flying pixels widen
      // a footprint past the gate (a 16 cm map measured 16.4–18.8 cm over ten frames at rest),
      // which kept it unrecognised for half a second.
      if (rec.candidates > 0) rejected_.push_back({centre, n, time_s});
      continue;
    }
    const float sigma = cfg_.confirm_frames > 1 || cfg_.polish_yaw_sigma > 0 ? yaw_sigma(c, rec) : 0.0f;
    if (cfg_.confirm_frames > 1 && sigma > cfg_.confirm_yaw_sigma) {
      // Tracked from here, reported once confirm_frames frames agree (confirm_tentative).
      Track t{0, rec.model, start_track(rec.T_table_object, time_s), rec.ambiguous, false, true, 0, 0, -1, {}};
      remember_cluster(t, c, time_s);
      tracks_.push_back(std::move(t));
      continue;
    }
    // Reported now; a yaw the points fix to between polish_yaw_sigma and confirm_yaw_sigma gets
    // the joint fit on this frame's points (PipelineConfig::polish_yaw_sigma).
    const Pose T_first = cfg_.polish_yaw_sigma > 0 && sigma > cfg_.polish_yaw_sigma
                             ? planar_fit(c.points_table, db_.model(static_cast<size_t>(rec.model)), rec.T_table_object)
                             : rec.T_table_object;
    Track t{reuse_lost_id(rec.model, T_first, time_s), rec.model, start_track(T_first, time_s), rec.ambiguous, false, false, 0, 0, -1, {}};
    tracks_.push_back(t);
    out.objects.push_back({t.id, t.model, db_.model(static_cast<size_t>(t.model)).name(), TrackStatus::recognised,
                           T_first, 1.0f, false, rec.ambiguous});
  }
  confirm_tentative(time_s, out);
  lost_.erase(std::remove_if(lost_.begin(), lost_.end(), [&](const LostTrack& l) { return time_s - l.time_s > cfg_.forget_lost_after_s; }),
              lost_.end());
  out.timings.recognition_ms = ms_since(t0);
  if (above_model) poses_onto_plane(out);
  // 4. The bodies' rim pixels the isolated-point filter dropped (a fingertip's lowest visible
  //    points, body_edges.hpp), after tracking and recognition, which keep preprocess's clusters.
  t0 = std::chrono::steady_clock::now();
  {
    std::vector<std::pair<const ObjectModel*, Pose>> live;  // the tracked objects, T_object_table
    for (const TrackedObject& o : out.objects)
      if (o.status != TrackStatus::lost) live.emplace_back(&db_.model(static_cast<size_t>(o.model)), o.T_table_object.inverse());
    const float band = cfg_.body_edges.object_band;
    ObjectPointTest object_point;
    if (!live.empty() && band > 0)
      object_point = [&live, band](const Eigen::Vector3f& p) {
        for (const auto& [model, T_object_table] : live) {
          const Eigen::Vector3f q = T_object_table * p;
          const Aabb& b = model->bounds();
          if ((q.array() < b.min.array() - band).any() || (q.array() > b.max.array() + band).any()) continue;
          if (model->nearest_fast(q).distance < band) return true;
        }
        return false;
      };
    attach_body_edges(depth, rays_, T_table_camera_, cfg_.preprocess.height_threshold, pre.above_pixels, out.bodies, cfg_.body_edges, edge_scratch_,
                      object_point);
  }
  out.timings.preprocess_ms += ms_since(t0);
  out.timings.total_ms = ms_since(t_frame);
  return out;
}

}  // namespace flowput::perception
