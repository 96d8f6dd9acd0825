#pragma once
// 6-DoF resting-pose search for models whose up direction is unknown (issue 3): a scan or a
// one-view cloud recorded elsewhere, in a frame of its own (pcl_milk's tutorial model of the
// milk carton). recognize() (recognition.hpp) is planar: it needs the model's up and a top view
// that can hold the cluster, and its coverage counts the model's upward-facing surface; a
// one-view model in an unknown frame passes neither.
//
// Here:
//  1. Candidate up directions of the model: ± the normals of its large planar faces (a carton
//     rests on a face, and its top is one) and ± its three principal axes (the long axis of a
//     standing object). Directions within distinct_up of one another count once.
//  2. For each up whose rested model (up → +z, its lowest point on z = 0) is about as high as the
//     cluster, and each of yaw_steps yaws: the centroid of what the camera would see of the model
//     put on the cluster's (a partial model's own centroid lies towards the faces its camera saw),
//     a few planar ICP steps (x, y, yaw).
//  3. The best few candidates (by the partial-model score below): 6-DoF ICP, on the cluster points
//     the model can explain (inside its silhouette), twice, with shrinking cut-offs.
//  4. Score, made for a PARTIAL model: what the model shows of itself must be in the scene, and
//     what the scene shows where the model is must lie on the model:
//       - the model's camera-facing, unoccluded points at the pose (normal towards the camera, the
//         front-most along their ray through an angular z-buffer): `coverage` = the share of them
//         with a cluster point within coverage_radius (a one-view model's unseen back simply has no
//         points, and costs nothing);
//       - `overlap` = the share of the cluster's points inside the model's silhouette (the same
//         angular grid), and `score` = their mean distance to the model surface (truncated at
//         distance_cap). Cluster points outside the silhouette are the object's parts the model
//         never saw (or something else): they are not scored, but overlap must be large enough
//         that a small model is not fitted into a corner of a big cluster.
//     Accepted: score ≤ max_mean_distance, coverage ≥ min_coverage, overlap ≥ min_overlap and at
//     least min_visible camera-facing model points; the lowest cost score + distance_cap ·
//     (1 − coverage) wins.
//
// Frames: the cluster in the table frame (z up, z = 0 the table); the model cloud in its file's
// frame, the ObjectModel in the cloud's principal frame (UnknownUpModel::T_model_file);
// T_camera_table places the camera (the visibility test needs it). Metres, radians.
// distance_cap must not exceed ObjectModelConfig::fast_margin (12 mm): points off the model's
// distance grid are counted at the cap without a search.
// Thread safety: recognize_unknown_up() and the const methods may run concurrently.
#include <memory>
#include <string>
#include <vector>

#include "core/point_set.hpp"
#include "core/pose.hpp"
#include "perception/object_model.hpp"
#include "perception/scene_recognition.hpp"

namespace flowput::perception {

struct UnknownUpConfig {
  // 1. Up candidates.
  float face_inlier_distance = 0.004f;   // metres: a point this near a plane belongs to that face
  float face_min_share = 0.08f;          // a planar face holds at least this share of the model's points
  int max_faces = 4;                     // large planar faces looked for, at most
  float distinct_up = 0.17f;             // radians (≈ 10°): closer up directions count as one
  // The model's surface samples (ObjectModelConfig::tracking_spacing, also its distance grid's
  // cell): 3 mm instead of tracking's 2 mm, a third of the samples to score and grid cells to build.
  float model_spacing = 0.003f;          // metres
  // 2. Planar search. Only ups whose rested model is about as high as the cluster (98th
  // percentiles) are tried: |model − cluster| ≤ height_tolerance + height_tolerance_share × cluster.
  float height_tolerance = 0.01f;        // metres
  float height_tolerance_share = 0.2f;   // of the cluster's height (a one-view model may miss a strip at its base)
  int yaw_steps = 12;                    // yaws tried per up (every 30°): a partial view's principal axes are not the object's
  float voxel = 0.005f;                  // metres: cluster downsampling for ICP and the score
  int max_icp_points = 300;              // ICP uses at most this many cluster points (evenly strided)
  std::vector<float> planar_cutoffs = {0.03f, 0.015f};  // metres
  int planar_iterations = 8;             // per stage
  // 3. 6-DoF refinement of the best few.
  int refine_candidates = 6;             // candidates refined in 6 DoF
  std::vector<float> full_cutoffs = {0.015f, 0.008f, 0.005f};  // metres
  int full_iterations = 10;              // per stage
  int rounds = 2;                        // 6-DoF ICP runs, the silhouette recomputed before each
  // 4. Score.
  float view_cell = 0.005f;              // metres at the cluster's depth: the angular grid of silhouette and z-buffer
  float occlusion_depth = 0.01f;         // metres: a model point this far behind its cell's front-most one is hidden
  float facing_cos = 0.17f;              // a model point faces the camera when cos(normal, ray to camera) exceeds this (≈ 80°)
  float coverage_radius = 0.006f;        // metres
  float distance_cap = 0.01f;            // metres
  float max_mean_distance = 0.003f;      // metres (scene_recognition scales it with the sensor's noise)
  float min_coverage = 0.8f;             // 0..1
  float min_overlap = 0.5f;              // 0..1
  int min_visible = 150;                 // camera-facing unoccluded model samples (model_spacing apart, ≈ 0.69 per spacing²: 150 ≈ 20 cm²)
};

// Candidate up directions (unit, file frame) of a cloud with normals: ± principal axes, ± large
// planar faces' normals, distinct. Throws std::invalid_argument for a cloud without normals or
// with fewer than 10 points.
std::vector<Eigen::Vector3f> candidate_up_directions(const PointSet& cloud_file, const UnknownUpConfig& cfg = {});

// A model whose up is unknown: the ObjectModel of the cloud in its principal frame (centroid at
// the origin, principal axes along x, y, z), and its candidate up directions in that frame.
class UnknownUpModel {
 public:
  // `cloud_file` needs normals (estimate_normals). Throws std::invalid_argument when it has none
  // or is too small.
  UnknownUpModel(std::string name, const PointSet& cloud_file, const UnknownUpConfig& cfg = {});
  ~UnknownUpModel();
  UnknownUpModel(UnknownUpModel&&) noexcept;
  UnknownUpModel& operator=(UnknownUpModel&&) noexcept;

  const std::string& name() const;
  const ObjectModel& model() const;                 // object frame: the cloud's principal frame
  const Pose& T_model_file() const;                 // file frame → the model's object frame
  const std::vector<Eigen::Vector3f>& ups() const;  // candidate ups, model frame

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct UnknownUpResult {
  bool found = false;
  Pose T_table_file = Pose::Identity();   // the model file's frame in the table frame
  Pose T_table_model = Pose::Identity();  // UnknownUpModel::model()'s frame in the table frame
  int up = -1;                            // index into ups() the winner started from
  float score = 0;                        // metres: mean distance of the cluster's points inside the silhouette
  float coverage = 0;                     // 0..1
  float overlap = 0;                      // 0..1
  int visible = 0;                        // camera-facing model points at the pose
  int candidates = 0;                     // poses aligned (planar)
  std::string reason;                     // why not (empty when found)
};

// The cluster (table frame, the table cut off) against one model with unknown up.
UnknownUpResult recognize_unknown_up(const std::vector<Eigen::Vector3f>& cluster_table, const UnknownUpModel& model,
                                     const Pose& T_camera_table, const UnknownUpConfig& cfg = {});

// The partial-model score of a given pose (what recognize_unknown_up accepts on): for tests and
// diagnostics.
UnknownUpResult score_unknown_up(const std::vector<Eigen::Vector3f>& cluster_table, const UnknownUpModel& model,
                                 const Pose& T_table_model, const Pose& T_camera_table, const UnknownUpConfig& cfg = {});

// ---- in a scene (flowput recognize --up NAME=search) ----

// `base` with the sensor's scale of `setup` (scene_recognition.hpp): the mean-distance limit and
// the coverage radius never below the planar recognition's (which grow with the noise σ_z), the
// view cell at least two pixels.
UnknownUpConfig scaled_unknown_up_config(const SceneSetup& setup, UnknownUpConfig base = {});

struct UnknownUpObject {
  int cluster = -1;                       // index into SceneRecognition::pre.clusters
  int model = -1;                         // index into the models, -1 when none fits
  UnknownUpResult result;                 // the best model's (found or not, with the reason)
  Pose T_camera_file = Pose::Identity();  // when found: the model file's frame in the camera frame
};

// Every off-border cluster of `rec` that the planar database did not recognise, against each of
// `models`: the accepted fit of lowest cost wins. One entry per such cluster.
std::vector<UnknownUpObject> recognize_scene_unknown_up(const SceneRecognition& rec, const SceneSetup& setup,
                                                        const std::vector<UnknownUpModel>& models, const UnknownUpConfig& cfg);

}  // namespace flowput::perception
