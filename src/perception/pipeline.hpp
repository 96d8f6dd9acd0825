#pragma once
// The per-frame perception path (DESIGN.md "One frame", §4.1–4.3): preprocess the organised depth
// image, track every known object from its last pose, and recognise the clusters nothing claims.
//
// Perception holds the tracks between frames and nothing else; each stage it calls is a pure
// function (preprocess, track, recognize). Not thread-safe: one Perception per camera, fed in time
// order. The ModelDatabase must outlive it.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/camera_model.hpp"
#include "perception/body_edges.hpp"
#include "perception/body_split.hpp"
#include "perception/preprocess.hpp"
#include "perception/recognition.hpp"
#include "perception/scene_pixels.hpp"
#include "perception/table_model.hpp"
#include "perception/tracker.hpp"

namespace flowput::perception {

struct PipelineConfig {
  PreprocessConfig preprocess;
  // The per-pixel table (table_model.hpp): learned from the first frames, followed online; the
  // table pose given (or found) is refined onto it. enabled = false: height above the plane.
  TableModelConfig table_model;
  // With the table model: recognition and tracking see each point's height above the table under
  // it (its plane-frame z less the model's height at its pixel beyond the model's standard error
  // there: table_relative.hpp, TableUnder; on a flat table the plane), so an object
  // on a sagging or warped part of the table stands at z = 0 of its model; reported poses are
  // raised by the table under the object, back into the plane's frame; bodies stay in it. false:
  // points above the plane (the model only removes the table).
  bool points_above_table_model = true;
  RecognitionConfig recognition;
  TrackerConfig tracker;
  float claim_margin = 0.01f;          // metres around a tracked object's box that claim a cluster's points
  float claim_share = 0.3f;            // a cluster is the tracked object's when this share of it lies in its box
  float reacquire_radius = 0.10f;      // metres: a recognised object this close to where a lost one was keeps its id
  double forget_lost_after_s = 30.0;   // seconds a lost track's id is kept for re-acquisition
  double retry_rejected_after_s = 0.5; // seconds before a cluster recognition rejected is tried again (same place and size)
  // While a hand touches an object, the two are one body cluster and the hand is in the tracker's
  // crop: a finger beside a side pulls the ICP pose towards it (≈ 5 mm on a 10 cm block). Body
  // points (of clusters reaching the image border) in the predicted box that lie farther than
  // this from the model surface at the predicted pose — plus the distance the prediction may be
  // off, the track's speed × the frame time — are left out of ICP (not of the confidence: the
  // hand still occludes what it covers). Metres; 0 keeps every point. 2.5 mm ≈ 2 σ of the depth
  // noise at 1 m (Kinect v2: 1.3 mm), well inside a touching fingertip's 8 mm radius; measured
  // in touch_bench: 4 mm left a 3.7 mm pull on the block's sides, 2.5 mm leaves 2.1-2.6 mm.
  float body_exclude_distance = 0.0025f;
  // Held objects (§9.3: the paper lost an object as soon as a hand lifted it). A tracked object
  // with a body in its box whose table-bound (planar) alignment fails or fits badly is aligned
  // again in 6 DoF on its whole box, hand included, then refined on the points the model explains
  // (the rest is the hand). It counts as held, and is tracked in 6 DoF, once that pose is this far
  // off the table: its bottom above it, or tilted. Below the `rest_*` bounds it is put down again:
  // the pose snaps back onto the table and tracking returns to 3 DoF.
  float held_lift = 0.006f;            // metres of the pose above the table (≈ 4 σ of Kinect v2 depth noise at 1 m)
  float held_tilt_deg = 4.0f;          // degrees from upright
  float rest_lift = 0.003f;            // metres
  float rest_tilt_deg = 2.0f;          // degrees
  float held_refit_rms = 1.5f;         // planar fit RMS above this many noise_rms: try 6 DoF (with a body in the box)
  // The bodies handed on (FrameResult::bodies) get back their rim pixels that the isolated-point
  // filter dropped (body_edges.hpp: a fingertip's lowest visible points); rings = 0: off.
  BodyEdgeConfig body_edges;
  // Objects that arrive in a hand (§9.3): a body cluster holding no tracked object is searched
  // for the known models (body_split.hpp) every body_split.every_frames frames; a model found
  // there in `held_confirmations` searches in a row, each within held_confirm_distance plus
  // held_confirm_speed × the time between them of the last, becomes a held track.
  BodySplitConfig body_split;
  int held_confirmations = 2;
  float held_confirm_distance = 0.01f; // metres
  float held_confirm_speed = 0.5f;     // m/s: a hand carrying an object moves it at most this fast
  // Small objects' first yaw over several frames (docs/PERCEPTION.md, "Confirming tentative
  // tracks: small objects' first yaw"). One frame's points fix the yaw of a 3 cm box to σ ≈ 2–3° and of a 3 cm
  // blob to σ ≈ 8–9° (whose half-turn fits nearly as well), and the tracker holds whatever yaw
  // recognition reported (it cannot do better from the same few points). A recognised object whose
  // yaw σ from that frame's points (ICP's yaw information at the recognised pose, the tracker's
  // last stage, σ = prior_noise_sigma / √I) exceeds confirm_yaw_sigma becomes a *tentative* track:
  // tracked, claiming its cluster, but not reported (no id, not in FrameResult::objects) until
  // its cluster has been seen in confirm_frames frames. Then the points of those frames, each
  // taken into the track's object frame at that frame's (reported) pose, cropped to the model's
  // box + 4 mm and all put at the current pose, are recognised again as one cluster: every
  // candidate yaw (the half-turn included) scored over all the frames' points; then planar
  // point-to-plane ICP on all of them (the tracker's last stage, no prior) from that pose. If that
  // finds the same model within confirm_distance of the track, the object is reported
  // (TrackStatus::recognised) at that pose; otherwise the model the one frame accepted is
  // reported at the tracked pose refined by that ICP fit on all the frames' points. Rotationally symmetric models (their yaw is
  // arbitrary) and well-seen ones (the 5 × 5 × 2 cm box: σ ≈ 1°) are reported at once, as before.
  // Latency: confirm_frames − 1 frames (9 = 0.3 s at 30 Hz; the issue allows 0.5 s for
  // re-acquisition). 10, not 3–5: the 3 cm blob's yaw σ is 8–9° a frame, ≈ 3° over 8 frames; with
  // 4 frames 4 of 8 sweep trials were within 5°, with 6 frames 7 of 8, with 8 frames 7 of 8 (worst
  // 5.1°), with 10 and with 12 frames 16 of 16 for both the 3 × 3 × 1.5 box and blob (worst 4.8° /
  // 4.5° at 10, 4.0° / 4.7° at 12: `recognition_sweep_bench size --trials 16 --confirm-frames K`).
  // confirm_frames ≤ 1: off.
  int confirm_frames = 10;
  float confirm_yaw_sigma = 0.026f;     // radians (1.5°)
  float confirm_distance = 0.01f;       // metres
  int confirm_max_frames = 24;          // a tentative track not confirmed within this many frames is dropped
  // Objects reported at once whose yaw σ from the frame is still above this (4 and 5 cm boxes:
  // 0.8–1.5°) get the same joint fit on that one frame's points before they are reported:
  // recognition's point-to-point refinement left a 4 × 4 × 2 and a 5 × 5 × 2 cm box 6° off where
  // the points fix the yaw to ≈ 1°. Larger objects (σ below it) are reported as recognised. 0: off.
  float polish_yaw_sigma = 0.0087f;     // radians (0.5°)
  // Bounded time: what the table (a wrong pose, a warped or drifting table) leaks into the
  // clusters must not cost a frame. A cluster is turned away at once (FrameResult::turned_away)
  // when it is giant — wider than giant_factor × the largest model's footprint diagonal plus
  // giant_margin — or table-like — its highest point below table_like_height × the lowest model's
  // height; a border cluster covering more than max_body_share of the image is the table, not a
  // body. Recognition stops starting clusters once it has been given recognition_budget_points
  // points in a frame (work: deterministic, the same result on any machine) or has run
  // recognition_budget_ms (time: for live use); the clusters left are deferred
  // (FrameResult::deferred) and tried in the next frames. The first cluster of a frame always runs.
  int recognition_budget_points = 20000;  // points a frame (cluttered_table's six clusters: ≈ 9000); 0: none
  double recognition_budget_ms = 0;       // ms a frame; 0: none
  float giant_factor = 1.5f;           // × the largest model's footprint diagonal
  float giant_margin = 0.03f;          // metres
  float table_like_height = 0.4f;      // × the lowest model's height
  float max_body_share = 0.25f;        // 0..1 of the image's pixels
};

struct BodyPoints;  // pipeline.cpp

enum class TrackStatus { recognised, tracked, lost };
const char* to_string(TrackStatus s);

struct TrackedObject {
  int id = 0;                 // stable over frames, kept across loss and re-acquisition
  int model = -1;             // index into the ModelDatabase
  std::string model_name;
  TrackStatus status = TrackStatus::tracked;
  Pose T_table_object = Pose::Identity();
  float confidence = 0;       // 0..1 (tracker.hpp: Confidence)
  bool moving = false;
  bool ambiguous = false;     // recognised with rotationally symmetric alternatives
  bool held = false;          // lifted off the table (by a hand): tracked in 6 DoF
  // Metres: the table model's height above the plane under the object beyond its standard error
  // (table_relative.hpp: 0 where the model cannot tell the table from the plane), included in the pose's z
  // (PipelineConfig::points_above_table_model); z − table_height is its height above the table.
  float table_height = 0;
};

struct StageTimings {
  double preprocess_ms = 0, tracking_ms = 0, recognition_ms = 0, total_ms = 0;
};

struct FrameResult {
  double time_s = 0;
  std::vector<TrackedObject> objects;  // tracked and just recognised; lost ones in the frame they were lost
  std::vector<Cluster> bodies;         // clusters touching the image border: arms and hands (→ touch)
  int clusters = 0, recognition_attempts = 0;
  int deferred = 0;     // clusters left for the next frame: the recognition budget was spent
  int turned_away = 0;  // clusters not recognised at all: giant or table-like (PipelineConfig)
  TableStatus table;    // the table model's state (state none and a message when no table is known)
  StageTimings timings;
};

class Perception {
 public:
  // T_table_camera: the table pose to start from (refined onto the table model when enabled).
  Perception(const ModelDatabase& db, const CameraModel& camera, const Pose& T_table_camera, PipelineConfig cfg = {});
  // No table pose: it is found in the frames (TableModel::observe); until then process() reports
  // no objects and says why in FrameResult::table.
  Perception(const ModelDatabase& db, const CameraModel& camera, PipelineConfig cfg = {});

  FrameResult process(const DepthImage& depth, double time_s);

  const PipelineConfig& config() const { return cfg_; }
  // The table pose in use (refined), nullopt while none is known. Object poses are in its frame.
  const std::optional<Pose>& T_table_camera() const { return table_pose_; }
  // The table model: to load one (TableModel::load) before the first frame, or save it.
  TableModel& table_model() { return table_; }

 private:
  struct Track {
    int id;
    int model;
    TrackState state;
    bool ambiguous;
    bool held = false;
    // Tentative (PipelineConfig::confirm_frames): not reported yet, id 0. The points of its
    // cluster in each frame seen, in the object frame at that frame's pose.
    bool tentative = false;
    int age = 0;                             // frames since recognition
    int seen_frames = 0;                     // frames whose cluster points are in seen_object
    double last_seen_s = -1;
    std::vector<Eigen::Vector3f> seen_object;
  };
  struct LostTrack {
    int id, model;
    Pose T_table_object;
    double time_s;
  };
  struct HeldCandidate {  // an object found in a body, not yet confirmed (PipelineConfig::held_confirmations)
    int model;
    Pose T_table_object;
    double time_s;
    int finds;
  };
  struct Rejected {
    Eigen::Vector3f centre;
    int points;
    double time_s;
  };
  bool claimed(const Cluster& c) const;
  int claiming_track(const Cluster& c) const;  // index into tracks_, -1 when none claims it
  float yaw_sigma(const Cluster& c, const RecognitionResult& rec) const;
  Pose planar_fit(const std::vector<Eigen::Vector3f>& points, const ObjectModel& model, const Pose& T) const;
  void confirm_tentative(double time_s, FrameResult& out);
  std::optional<TrackResult> lifted_alignment(const TrackState& state, const ScenePixels& scene,
                                              const BodyPoints& in_body, const ObjectModel& model, double time_s) const;
  int reuse_lost_id(int model, const Pose& T_table_object, double time_s);
  bool holds_track(const Cluster& body) const;
  bool find_held(const Cluster& body, int width, int height, double time_s, FrameResult& out);
  void set_table_pose(const Pose& T_table_camera);
  bool turned_away(const Cluster& c, size_t image_pixels);
  void measure_models();
  void poses_onto_plane(FrameResult& out) const;  // PipelineConfig::points_above_table_model

  const ModelDatabase& db_;
  const std::vector<Eigen::Vector3f> rays_;  // one per pixel; const: preprocess need not compare them each frame
  RayBounds ray_bounds_;  // rays_ condensed: which pixels a track's box can reach
  Pose T_table_camera_;
  CameraModel camera_;  // recognition's view of the frame (RecognitionConfig::occlusion)
  std::optional<Pose> table_pose_;  // T_table_camera_ once known
  PipelineConfig cfg_;
  TableModel table_;
  float largest_footprint_ = 0, lowest_height_ = 0;  // metres, over the database's models
  size_t measured_models_ = 0;                        // models those two were measured over
  std::vector<Track> tracks_;
  std::vector<LostTrack> lost_;
  std::vector<Rejected> rejected_;
  std::vector<HeldCandidate> held_candidates_;
  int frames_since_split_ = 0;
  PreprocessScratch scratch_;
  BodyEdgeScratch edge_scratch_;
  std::vector<Eigen::Vector3f> icp_scene_;  // a track's ICP crop (work buffer, no state between frames)
  int next_id_ = 1;
};

}  // namespace flowput::perception
