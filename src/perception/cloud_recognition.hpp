#pragma once
// Recognition and following of a PARTIAL model (a mesh of one side of an object, as one camera
// saw it) in UNORGANISED clouds (a grid-subsampled capture, no pixel grid): the path beside the
// per-frame organised pipeline (preprocess.hpp works on depth images; this works on a k-d tree).
//
//   cloud (camera frame) --segment_cloud--> desk plane (RANSAC + least squares, table_plane.hpp),
//   the points above it, Euclidean clusters (k-d tree region growing)
//   --recognize_partial--> for each cluster (and, for a cluster wider than the model, for windows
//   of the model's size inside it): candidate orientations (the model's up = the desk's normal for
//   each of 8 directions across its view axis, its view axis turned towards the camera, then a
//   few yaws either side), model → scene 6-DoF point-to-plane ICP, scored model → scene
//   --follow_partial--> the next frame: the same ICP from the previous pose, re-recognition when
//   the fit fails.
//
// Why model → scene: a one-view model is a subset of the object's surface, so every one of its
// points the camera can see must have a scene point near it (the score), while the scene's points
// of the object's other side have nothing to match on the model (the cluster → model score of
// recognition.hpp is 6.7–11 mm for the bunny of tx_bunny_desk whatever the pose). The other
// direction runs only over the part of the scene the model can explain: the scene points inside
// the model's bounding box at the pose must lie on its surface (a bigger object around the model
// fails that).
//
// Frames: camera frame (x right, y down, z forward), metres; the model in its file's frame;
// poses T_camera_object map the model's file frame into the camera frame. Pure functions.
#include <memory>
#include <string>
#include <vector>

#include "core/point_set.hpp"
#include "core/pose.hpp"
#include "perception/object_model.hpp"
#include "perception/table_plane.hpp"

namespace flowput::perception {

struct CloudSegmentationConfig {
  TablePlaneConfig table;           // the desk plane's RANSAC; inlier_band widened to 4.5 × the first fit's RMS
  float min_height = 0.006f;        // metres above the desk from which a point is off the desk (at least 3 × the fit's RMS)
  // Euclidean clustering: points closer than this are one object; 0 = 2.5 × the cloud's median
  // point spacing (grid-subsampled clouds have a fixed spacing, ~7 mm for tx_bunny_desk).
  float cluster_tolerance = 0;      // metres
  int min_cluster_points = 20;
};

struct CloudCluster {
  std::vector<int> indices;         // into CloudScene::above
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  // camera frame
  Eigen::Vector2f extent_min = Eigen::Vector2f::Zero(), extent_max = Eigen::Vector2f::Zero();  // desk frame x, y
  float height = 0;                 // metres above the desk (highest point)
};

// An unorganised capture split into the desk and what is on it, with a k-d tree over the points
// above the desk (owned here: movable, not copyable).
class CloudScene {
 public:
  CloudScene();
  ~CloudScene();
  CloudScene(CloudScene&&) noexcept;
  CloudScene& operator=(CloudScene&&) noexcept;

  bool ok = false;
  std::string reason;               // why not (too few points, no plane)
  TablePlaneFit plane;
  Pose T_camera_table = Pose::Identity();
  float spacing = 0;                // median point spacing, metres
  float min_height = 0;             // metres: points at or below this height above the desk are the desk
  std::vector<Eigen::Vector3f> above, above_normals;  // camera frame, the points off the desk (normals towards the camera)
  std::vector<CloudCluster> clusters;  // largest first

  struct Nearest {
    int index = -1;                 // into above, -1 when none within the search radius
    float distance = 0;             // metres, point to point
    float surface_distance = 0;     // metres: to the point's tangent plane when within reach, else point to point
  };
  // The above-desk point nearest to p (camera frame) within max_distance.
  Nearest nearest(const Eigen::Vector3f& p, float max_distance) const;
  // Points of `above` within radius of p (camera frame).
  std::vector<int> within(const Eigen::Vector3f& p, float radius) const;

  struct Index;
  std::unique_ptr<Index> index;
};

// Throws InputError("segment_cloud", ...) for fewer than 100 finite points.
CloudScene segment_cloud(const PointSet& cloud_camera, const CloudSegmentationConfig& cfg = {});

// A one-view model: the ObjectModel of the mesh (its file frame), its view direction (area-
// weighted mean normal: the side its camera saw, towards that camera) and the samples used.
struct PartialModel {
  explicit PartialModel(ObjectModel m);
  ObjectModel model;
  Eigen::Vector3f view = Eigen::Vector3f::UnitZ();  // unit, model frame
  Eigen::Vector3f centre = Eigen::Vector3f::Zero(); // centroid of the surface samples, model frame
  float radius = 0;                 // metres: largest distance of a sample from the centre
  std::vector<Eigen::Vector3f> icp_points, icp_normals;    // ~4 mm apart, model frame
  std::vector<Eigen::Vector3f> score_points, score_normals;  // ~2 mm apart (the tracking cloud)
};

struct PartialRecognitionConfig {
  int up_directions = 8;            // candidate ups across the view axis (every 360° / n)
  std::vector<float> yaw_offsets_deg = {-60, -30, 0, 30, 60};  // degrees about the desk normal from "view axis towards the camera"
  std::vector<float> icp_cutoffs = {0.04f, 0.02f, 0.01f, 0.006f};  // metres, coarse to fine (model → scene)
  int icp_iterations = 12;          // per stage
  // Every start runs the first coarse_stages stages; the refined_candidates of each cluster with
  // the most model samples near the scene after them run the rest.
  size_t coarse_stages = 2;
  size_t refined_candidates = 6;
  std::vector<float> follow_cutoffs = {0.05f, 0.025f, 0.012f, 0.006f};  // metres: frame to frame (motion of a few cm)
  float visible_cos = 0.2f;         // a model point counts when its normal faces the camera by more than this (cos)
  float inlier_distance = 0.005f;   // metres: a visible model point is explained with a scene surface this near
  float min_inlier_share = 0.8f;    // of the visible model points
  float max_inlier_rms = 0.003f;    // metres, RMS surface distance of the explained points
  // Of the model's samples more than inlier_distance under the desk plane. Not 0: the best fits
  // of the tx_bunny_desk bunny leave 10-14 % of the mesh under the fitted desk (the mesh is the
  // Stanford bunny, not a scan of that print; pulling it onto the desk worsened every other
  // score), so this only rejects a model sunk into the desk (a fit to a flat object).
  float max_below_share = 0.25f;
  float min_visible_share = 0.2f;   // of the model's samples facing the camera above the desk cut (the bunny: 0.37-0.53)
  float box_margin = 0.005f;        // metres around the model's bounding box for the explainable-scene term
  float max_unexplained_share = 0.15f;  // of the scene points in that box farther than inlier_distance from the model
  float min_cluster_share = 0.3f;   // a cluster with fewer points than this × the model's expected count is not tried
  float window_step = 0.7f;         // × the model's radius: window spacing inside clusters wider than the model
};

struct PartialFit {
  bool found = false;
  Pose T_camera_object = Pose::Identity();
  int cluster = -1;                 // the cluster it was found in (recognition), -1 when tracked
  int visible = 0;                  // visible model points (score samples) above the desk cut
  float visible_share = 0;          // visible / all score samples
  float below_share = 0;            // score samples more than inlier_distance under the desk
  float inlier_share = 0;           // of them within inlier_distance of the scene surface
  float inlier_rms = 0;             // metres, RMS surface distance of those
  float unexplained_share = 0;      // scene points in the model's box not on its surface
  int box_points = 0;               // scene points in the model's box
  int candidates = 0;               // ICP starts tried
  std::string reason;               // why not found
};

// Scores the model at a pose (no ICP).
PartialFit score_partial(const CloudScene& scene, const PartialModel& model, const Pose& T_camera_object,
                         const PartialRecognitionConfig& cfg = {});

// Model → scene point-to-plane 6-DoF ICP against scene.above (only points within the cut-off of a
// visible model point count), stages with the given cut-offs.
Pose align_partial(const CloudScene& scene, const PartialModel& model, const Pose& T_camera_object_initial,
                   const std::vector<float>& cutoffs, int iterations_per_stage, float visible_cos = 0.2f);

struct ClusterRecognition {
  int cluster = -1;
  PartialFit best;                  // the best-scoring candidate of that cluster, found or not
};

struct PartialRecognition {
  std::vector<ClusterRecognition> clusters;  // one per cluster tried or skipped
  PartialFit best;                  // the best accepted fit over all clusters (found = false if none)
};

PartialRecognition recognize_partial(const CloudScene& scene, const PartialModel& model, const PartialRecognitionConfig& cfg = {});

struct FollowStep {
  PartialFit fit;                   // the pose reported for this frame
  bool tracked = false;             // from the previous pose by ICP (else recognised from scratch)
  bool recognised = false;
};

// ICP from T_previous (coarse-to-fine follow_cutoffs), accepted by score_partial; when it is not
// accepted, recognize_partial. No previous pose: recognition.
FollowStep follow_partial(const CloudScene& scene, const PartialModel& model, const Pose* T_previous,
                          const PartialRecognitionConfig& cfg = {});

}  // namespace flowput::perception
