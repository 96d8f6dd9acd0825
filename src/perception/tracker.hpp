#pragma once
// Frame-to-frame tracking of one known object (§4.3): predict the pose with constant velocity and
// yaw rate, crop the scene to the model's box around the prediction, align with coarse-to-fine
// point-to-plane ICP, then smooth the pose while the object rests (movement detection: no
// smoothing, so no lag, while it moves) and rate the alignment.
//
// The confidence is built to drop when the alignment is wrong, which ICP's own inlier share does
// not reliably do (a shifted pose still has most scene points within a centimetre of the model).
// It checks the model against what the camera saw, cell by cell along the camera's rays: the
// model surface the camera should see must be explained by a scene point at the same range, and
// no scene point may lie behind it (free space the model would fill). See confidence_of().
//
// Frames: everything in the table frame (z up, z = 0 the table surface), metres, radians,
// seconds. Pure computation: no threads, no state outside the values passed in; thread-safe as
// long as the ObjectModel is not moved meanwhile.
#include <string>
#include <vector>

#include "core/pose.hpp"
#include "perception/icp.hpp"
#include "perception/object_model.hpp"

namespace flowput::perception {

struct ScenePixels;  // scene_pixels.hpp

struct TrackerConfig {
  // Crop: scene points inside the model's bounding box grown by this much (metres, object frame
  // at the predicted pose). Must exceed the prediction error; 2 cm covers 25 cm/s at 30 Hz with
  // a sudden turn.
  float box_margin = 0.02f;
  // ICP cut-off schedule (metres), coarse to fine. 5 cm catches a badly predicted frame, the
  // paper's 2.5 cm (§4.3) and 1 cm then keep hands and occluders from pulling the pose.
  std::vector<float> cutoffs = {0.05f, 0.025f, 0.01f};
  int max_iterations_per_stage = 10;
  // When a stage's rotation has converged (IcpConfig::converged_rim, metres; 0 = 1e-4 rad, which
  // is 5 µm at a 5 cm rim): when its last turn moved the model's rim by less than this. The
  // coarse stages only bring the pose into the fine stage's basin; the fine stage's answer is
  // the pose. Measured (docs/PERCEPTION.md, "Tracking (ICP)"): 0.1 mm and
  // 0.05 mm take 1.06 M of 24.5 M instructions off a cluttered_table frame and leave every cell
  // of the full occlusion grid as it was; 0.1 mm in the fine stage too took 1.4 M but lost one
  // of five trials at 80 % occlusion and 10 cm/s.
  float coarse_converged_rim = 0.0001f;
  float fine_converged_rim = 0.00005f;
  // Scene points used in all but the last stage: every n-th point of the crop (1 = all). The
  // coarse stages only need to get into the basin; the last stage uses every point.
  int coarse_subsample = 4;
  // At most this many scene points in the last stage and in the coarse stages (an even stride
  // through the crop). A 20 × 15 cm tangible at 95 cm is ≈ 4,000 pixels; 3-DoF point-to-plane ICP
  // needs far fewer than that, and every point costs a k-d tree query per iteration: capping them
  // is what keeps tracking near 0.3 ms an object. Noise of the fit shrinks as 1/√n: with 800
  // points and 1.5 mm per-point noise, ≈ 0.05 mm — far below the rest smoothing's effect.
  int max_fine_points = 800;
  int max_coarse_points = 250;
  // 3 DoF (x, y, yaw) on the table instead of 6 (objects rest on the table); z and tilt stay
  // those of the previous pose. Measured in tracker_test: planar is at least as accurate.
  bool planar = true;
  // Robust kernel of the last ICP stage (metres, 0 = off): Tukey's biweight on the point-to-plane
  // residual. Flying pixels along depth edges (an occluder's rim above the object, the object's
  // own silhouette) lie millimetres off the surface, inside the 1 cm cut-off; with 60 % of the
  // relief map covered they swung the yaw by ±3° from frame to frame. Measured on those frames
  // (ICP from the true pose): yaw RMS 1.45° plain, 0.46° at 6 mm, 0.51° at 8 mm, 0.57° at 2.5 mm.
  float tukey_scale = 0.006f;
  // Small objects (the larger side of the top view below this, metres): after the fine stage, one
  // more planar stage at the same cut-off on the point-to-point distance in the table plane
  // (IcpConfig::point_to_point_last). The flat 3 cm top of a 3 × 3 × 1.5 cm box fixes nothing but
  // z point-to-plane, its yaw rests on ≈ 20 side pixels, and the motion prior carried the yaw rate
  // of that noise on: 8–15° of drift over the minimum-size bench's slide. The scene points past
  // the model's outline were meant to pin the yaw. 0 = off, the default: since the constrained
  // 6-DoF solve and the motion prior landed, the stage hurts. Over 8 trials a shape, the 16 shapes
  // under 4.5 cm of the minimum-size bench tracked 61 of 128 trials without it and 33 with it
  // (0.045), better or equal on every shape (`recognition_sweep_bench size --trials 8
  // --small-object-size S`). Kept as an option for sensors whose small objects show more side.
  float small_object_size = 0.0f;
  // Motion prior (planar only, see IcpConfig): ICP is a MAP estimate around the predicted pose,
  // with these standard deviations of the prediction per frame. They bound how far the pose
  // goes where the visible points do not constrain it. 1° and 2 mm: a turn at 50 cm/s on a
  // 10 cm radius changes the yaw by 9.5° a frame, and the points hold it (the prior moves such
  // a well-seen pose by ≪ 0.1 mm); ICP's own yaw on a 60 %-occluded relief map seen from
  // straight above wanders by degrees.
  bool motion_prior = true;
  float prior_yaw_sigma = 0.0175f;          // radians
  float prior_translation_sigma = 0.002f;   // metres
  float prior_noise_sigma = 0.0015f;        // metres: point-to-plane noise of one scene point
  // The sigmas above are for one frame of this period (seconds); after a longer gap (dropped frames,
  // a camera that stalled) they grow with the number of frames missed, so a stale prediction does
  // not hold the pose away from what the points say.
  float prior_frame_period = 1.0f / 30;
  // Seconds the prediction runs the velocity and yaw rate on, at most. After a longer gap
  // (dropped frames, a stalled camera, a test that jumps ahead) a velocity that old says little,
  // and a stale one (the last frames of a push, an ICP slip under a hand) would put the crop
  // centimetres beside an object that stands still; the object is looked for where this much of
  // the motion would have taken it.
  float max_extrapolation_s = 0.2f;

  // Velocity (m/s) and yaw rate (rad/s): exponential smoothing of the frame-to-frame change of
  // the raw ICP pose, weight of the newest measurement (0..1].
  float velocity_gain = 0.6f;
  // The yaw rate learns from a frame by velocity_gain × α² instead of velocity_gain, α the share
  // of the frame's yaw innovation the points carried against the motion prior (yaw_observability():
  // the points' yaw information against the prior's, ≈ 1 for a well-seen object). Without it the
  // prior and the rate fed each other on objects whose yaw the points hardly fix (a 3 cm box:
  // α ≈ 0.1–0.2, σ of its yaw from one frame's points 2–3°; a 3 cm blob: α ≈ 0.01–0.02, σ 8–9°):
  // a rate taken from noise turned the prediction, the prior held ICP near it, and the change
  // measured was the rate again — a random walk of the rate, so the yaw drifted 5–14° over the
  // minimum-size bench's 5 cm slide. β = g α² is an alpha-beta filter's beta scaled as its alpha
  // (the steady-state optimum β ≈ α²/2 for small α), and is g itself when the points fix the yaw.
  bool yaw_rate_observability = true;
  // Movement detection (§4.3): moving when the raw pose is farther than these from the reported
  // one (a slow push), or the smoothed speed or yaw rate exceeds the rates below (the rates of
  // ICP jitter at rest are ≈ 5 mm/s and 0.07 rad/s, so these stay clear of it).
  float moving_jump = 0.0015f;          // metres the pose moved since the last report: translation, or
                                        // rotation × the footprint's half-size (rim arc length)
  float moving_speed = 0.02f;           // m/s of translation, or of the rim for the yaw rate
  // At rest the reported pose follows the raw one by this weight per frame (exponential filter;
  // 0.15 ≈ averaging the last ~12 frames). Moving: the raw pose is reported as it is.
  float rest_smoothing = 0.15f;

  // Confidence (see confidence_of()).
  // The depth camera's optical centre in the table frame (metres), from the calibration; the
  // default is the simulator's default camera.
  Eigen::Vector3f camera_position_table = Eigen::Vector3f(0.0f, -0.05f, 0.95f);
  float visibility_cell = 0.004f;   // radians (≈ 4 mm at 1 m): cell of the ray grid
  float range_tolerance = 0.006f;   // metres: a scene point this close in range explains the model
  float noise_rms = 0.0015f;        // metres: expected point-to-model RMS of a correct alignment
  int min_visible_cells = 20;       // fewer unoccluded model cells: nothing to confirm, confidence 0
  float min_confidence = 0.5f;      // below: this frame's alignment is rejected
  int frames_to_lose = 2;           // consecutive rejected frames before the track is lost
  // Not a setting but this call's input, optional: the scene's points by pixel (scene_pixels.hpp).
  // When it describes the very vector confidence_of rates against and the camera is where
  // camera_position_table says, the confidence visits only the pixels on its grid's rays instead
  // of the whole frame: the same points pass its tests, the same result. The pipeline sets it per
  // frame; it must outlive the call.
  const ScenePixels* scene_pixels = nullptr;
  // Also this call's input: true when the ICP points passed to track() are already the crop it
  // would make (the points inside the model's box grown by box_margin at the predicted pose, as
  // the pipeline takes them from the pixels under the box), so that track() does not crop them
  // again. The same points either way; the pipeline sets it.
  bool icp_points_in_box = false;
};

struct TrackState {
  Pose T_table_object = Pose::Identity();      // reported pose: smoothed at rest
  Pose T_table_object_raw = Pose::Identity();  // last accepted ICP pose (prediction starts here)
  Eigen::Vector3f velocity = Eigen::Vector3f::Zero();  // m/s, table frame
  float yaw_rate = 0;                          // rad/s about the table's z axis
  bool moving = false;
  double time_s = 0;                           // of the last update
  float confidence = 1;                        // 0..1 of the last frame
  int frames_lost = 0;                         // consecutive frames with a rejected alignment
};

// A fresh track from a recognised pose (at rest, confident).
TrackState start_track(const Pose& T_table_object, double time_s);

// The parts of the confidence, each 0..1 (1 = good), and the counts behind them.
struct Confidence {
  float value = 0;            // the product of the terms below; 0 when too little is visible
  float explained = 0;        // share of visible model cells with a scene point at their range
  float free_space = 0;       // 1 − share of visible model cells with a scene point behind them
  float residual = 0;         // exp(−(rms / noise_rms − 1)²) for rms > noise_rms, else 1
  int visible_cells = 0;      // model cells not occluded by something in front
  int occluded_cells = 0;
};

// Rates T_table_object against the scene (table frame, points above the table) for `model`.
// `icp_rms` is the point-to-model RMS of the inliers (metres).
Confidence confidence_of(const std::vector<Eigen::Vector3f>& scene_table, const ObjectModel& model, const Pose& T_table_object,
                         float icp_rms, const TrackerConfig& cfg = {});

// Scene points inside the model's bounding box grown by `margin` (metres) at T_table_object.
std::vector<Eigen::Vector3f> points_in_model_box(const std::vector<Eigen::Vector3f>& scene_table, const ObjectModel& model,
                                                 const Pose& T_table_object, float margin);

struct TrackResult {
  TrackState state;
  IcpResult icp;              // the final stage, on the full crop
  Confidence confidence;
  Pose T_table_predicted = Pose::Identity();
  int box_points = 0;
  bool lost = false;          // frames_lost reached frames_to_lose
  std::string reason;         // why this frame was rejected; empty when accepted
};

// One step: `previous` at its time, the scene at time_s (> previous.time_s; equal is allowed
// and predicts no motion). A rejected frame keeps the predicted pose and counts frames_lost.
TrackResult track(const TrackState& previous, const std::vector<Eigen::Vector3f>& scene_points_table, const ObjectModel& model,
                  double time_s, const TrackerConfig& cfg = {});
// The same with separate scenes: ICP aligns to `icp_points_table` (e.g. the scene without a
// touching hand's fingers, pipeline.cpp), the confidence rates against `scene_points_table` (all
// of it: a hand in front of the model still occludes it).
TrackResult track(const TrackState& previous, const std::vector<Eigen::Vector3f>& icp_points_table,
                  const std::vector<Eigen::Vector3f>& scene_points_table, const ObjectModel& model, double time_s,
                  const TrackerConfig& cfg = {});

// The share (0..1) of a frame's yaw innovation ICP takes from the points rather than from its
// motion prior: I / (I + noise² / σ_yaw²), I = IcpResult::yaw_information; 1 without a prior
// (and for 6-DoF ICP, which has none).
float yaw_observability(float yaw_information, const IcpConfig& icp);
// What the yaw rate's gain is multiplied by (TrackerConfig::yaw_rate_observability): α², or 1.
float yaw_rate_gain(float yaw_information, const IcpConfig& icp, const TrackerConfig& cfg);

// Where `state` predicts the object at time_s (constant velocity and yaw rate from its last
// accepted pose): the pose track() starts ICP from.
Pose predicted_pose(const TrackState& state, double time_s);

}  // namespace flowput::perception
