#pragma once
// Object recognition (§4.2): which known model, if any, is an unknown cluster, and where is it.
//
// The paper aligns each cluster to each model by the principal axis of their top views (the
// objects lie on the table, so only the yaw and the position in the table plane are unknown),
// tries θ and θ + π (four angles θ + kπ/2 for square footprints) and accepts the model whose
// mean fitness distance is below 2 mm. Here, beyond the paper:
//  - each candidate pose is refined by a few planar ICP steps (align_icp, planar = true);
//  - round footprints (cylinders, spheres) have no principal axis: their yaw is scanned densely;
//  - the score runs from the CLUSTER to the model (mean distance of the cluster's points to the
//    model surface), which tolerates what the camera cannot see (the underside, the bottom
//    2.5 mm cut with the table), and a coverage check runs the other way: the model's fitness
//    points that the camera should see must have cluster points near them. The score keeps a
//    small model from being accepted inside a bigger cluster; coverage keeps a big model from
//    being accepted on a small cluster;
//  - the accepted model's candidates are refined point to point (x, y, yaw), which uses the
//    outline of a flat top that point-to-plane distances ignore (small objects' yaw), and the
//    lowest point-to-point cost picks among them;
//  - candidate yaws that score within a margin of the best are reported: the model is
//    rotationally ambiguous (a square box has four equally good yaws).
//  - occlusion (occlusion_coverage.hpp), given the frame's depth image: model points whose pixel
//    shows something nearer the camera are unknown, not missing, in the coverage test, and a
//    cluster that something nearer borders gets relaxed footprint gates and candidate poses
//    that put the model's unseen part under the occluder.
//
// Frames: clusters and poses are in the table frame (z up, z = 0 the table surface); models in
// their own object frame with the base on z = 0 (ObjectModel). Metres and radians.
// Thread safety: recognize() and the const methods of ModelDatabase may run concurrently;
// ModelDatabase::add() must not run concurrently with anything else on the same database.
#include <memory>
#include <string>
#include <vector>

#include "core/pose.hpp"
#include "perception/icp.hpp"
#include "perception/object_model.hpp"
#include "perception/occlusion_coverage.hpp"

namespace flowput::perception {

// How top views are measured and classified. The database and recognize() use the same one
// (the database's), so model and cluster footprints are always comparable.
struct TopViewConfig {
  float cell = 0.004f;               // metres: grid cell of the top-view occupancy grid
  float min_height = 0.0025f;        // metres: model points below this are lost with the table (§4.1.2: 0.25 cm)
  float square_ratio = 0.85f;        // minor / major extent at or above which a footprint is square (4 yaws)
  float round_ratio = 0.85f;         // min / max width over all directions at or above which it is round (yaw scan)
  float visible_normal_z = 0.7f;     // model surface whose normal has z below this is not expected in view (≈ 45°)
  float visible_spacing = 0.004f;    // metres between the model's expected-visible points (coverage check)
  float symmetry_tolerance = 0.0003f;  // metres: mean point-to-plane distance of the turned model to itself (rotational symmetry)
};

enum class FootprintShape { rectangular, square, round };

// A top view in the table plane (for a model: its object frame seen from above).
struct Footprint {
  Eigen::Vector2f center = Eigen::Vector2f::Zero();  // metres: centroid of the occupied cells
  float angle = 0;                   // radians: direction of the major axis (defined mod π; mod π/2 if square)
  Eigen::Vector2f extents = Eigen::Vector2f::Zero();  // metres: width along the major axis, across it
  float height = 0;                  // metres: the 98th percentile of the points' heights (robust to flying pixels)
  float roundness = 0;               // min / max width over directions, 0..1 (1 = a disc)
  // Metres: the least and the largest width over directions (2° steps). Unlike `extents` they
  // do not depend on the principal axis, which a part of a footprint (an occluded cluster) need
  // not share with the whole; a part is never wider than the whole in either.
  float min_width = 0, max_width = 0;
  FootprintShape shape = FootprintShape::rectangular;
  int cells = 0;                     // occupied cells (0: empty input)
};

// Top view of points (z up); points at or below cfg.min_height are ignored. The major axis is the
// principal axis of the occupied cells (§4.2); for square footprints, whose principal axes are
// arbitrary, it is the direction of least width instead.
Footprint compute_footprint(const std::vector<Eigen::Vector3f>& points, const TopViewConfig& cfg = {});

// The known models and what recognition precomputes for each of them.
class ModelDatabase {
 public:
  explicit ModelDatabase(const TopViewConfig& cfg = {});
  ~ModelDatabase();
  ModelDatabase(ModelDatabase&&) noexcept;
  ModelDatabase& operator=(ModelDatabase&&) noexcept;

  // Returns the new model's index. Throws std::invalid_argument for a name already in use.
  int add(ObjectModel model);

  size_t size() const { return entries_.size(); }
  const ObjectModel& model(size_t i) const;
  const Footprint& footprint(size_t i) const;
  // Yaw offsets (radians) tried on top of the principal-axis alignment: {0, π}, {0, π/2, π, 3π/2}
  // for a square model with the 4-fold symmetry, or empty: a round or near-square footprint
  // without it, whose yaw recognize() scans (one yaw for a rotationally symmetric model).
  const std::vector<float>& candidate_yaws(size_t i) const;
  // Points of model(i)'s surface (object frame, visible_spacing apart) that a camera above
  // should see: facing up (normal z ≥ visible_normal_z), above the table cut and not under
  // another part of the model.
  const std::vector<Eigen::Vector3f>& visible_points(size_t i) const;
  // The model turned about its vertical axis (through its top-view centre) by any angle is
  // itself (a cylinder, a sphere, a cone): its yaw is undetermined, recognition tries one yaw and
  // reports the object as ambiguous (RecognitionResult::symmetric). Measured at add(): the model
  // turned by 20°, 45°, 90° and 160° lies within TopViewConfig::symmetry_tolerance of itself.
  bool rotationally_symmetric(size_t i) const;
  // Turns by 2π / order about that axis that map the model onto itself: 0 = any (symmetric),
  // 4 = a square box, 2 = a rectangular one, 1 = none (a blob, a car).
  int symmetry_order(size_t i) const;
  // The model's widths (metres) along its top view's major and minor axis, 2nd to 98th
  // percentile of its surface points in the upper half of its height (what a camera above sees
  // of its outline). RecognitionConfig::min_aligned_extent_ratio compares clusters with them.
  const Eigen::Vector2f& upper_widths(size_t i) const;
  // Object frame: where the vertical axis of that symmetry crosses the table (the centroid of
  // the model's tracking samples' x, y); a symmetric model's yaw is turned about it.
  const Eigen::Vector2f& symmetry_axis(size_t i) const;
  // -1 when no model has that name.
  int find(const std::string& name) const;
  // Builds now what the models otherwise build on first use (ObjectModel::nearest_fast's
  // distance grid, ≈ 0.1–0.3 s a tangible), so that the first recognition or track of each does
  // not pay for it. Perception calls it on construction; a single-frame recognize_scene() does
  // not (it would build grids of models its clusters never reach). Safe to call concurrently.
  void warm_up() const;
  const TopViewConfig& top_view_config() const { return cfg_; }

 private:
  struct Entry;
  TopViewConfig cfg_;
  std::vector<std::unique_ptr<Entry>> entries_;
};

struct RecognitionConfig {
  // Gates: models whose top view cannot hold the cluster are not tried at all.
  float extent_tolerance = 0.015f;   // metres a cluster's extents may exceed a model's (noise, flying pixels)
  float height_tolerance = 0.008f;   // metres a cluster may rise above a model's height
  // A cluster covering less top-view area than this share of a model's cannot reach
  // min_coverage (the margin below it allows for the camera's view of the sides), or more than
  // max_area_ratio times it, holds more than the model.
  float min_area_ratio = 0.6f;       // cluster / model occupied footprint cells
  float max_area_ratio = 1.4f;
  // An unoccluded cluster is as wide as its model; coverage (below) allows a fifth of the model
  // unseen, and so may its extents. Without this a 3 × 2 cm box passed for a 3 × 3 cm one
  // (coverage 0.8: the 4 mm coverage radius covers half the missing centimetre).
  float min_extent_ratio = 0.8f;     // cluster / model extent, along the major axis and across it
  // Yaw candidates for a round or near-square footprint of a model that is not rotationally
  // symmetric (a blob): the principal axis of so round an outline is noise, so the yaw is
  // scanned instead (every 30°) and the candidates scored against each other.
  int round_yaw_steps = 12;
  // After the refinement, the cluster's widths along the model's major and minor axis at the
  // found pose (2nd–98th percentile of its points in the upper half of the model's height) must
  // be at least this share of the model's (ModelDatabase::upper_widths). The footprint gate
  // above measures on 4 mm cells, which flying pixels at the rim widen by a cell or two: a
  // 3 × 2 × 1.5 cm box passed it (and coverage, 0.75–0.8) as the 3 × 3 × 1.5 cm model.
  float min_aligned_extent_ratio = 0.84f;
  float aligned_surface_distance = 0.003f;  // metres: only cluster points this near the model count for those widths
  // Planar ICP's normal equations are singular in the turn about a round object's own axis
  // (and nearly so for a near-round blob), and align_icp turns about its frame's origin: the
  // candidates of a sphere 28 cm from the table's origin ended 13 cm away (coarse inliers 0.00).
  // recognize() now runs ICP in a frame centred on the cluster, and a weak prior around each
  // candidate's start (a MAP term, IcpConfig::use_prior) bounds the step along the null space;
  // it moves a well-determined pose by ≪ 0.1 mm. Sigmas ≤ 0: no prior.
  float icp_prior_yaw_sigma = 0.5f;          // radians
  float icp_prior_translation_sigma = 0.05f; // metres
  // Cluster downsampling (voxel centroids): coarse for the first ICP stages, fine for the last
  // stage and the score (§4.2 scores on a 1 cm model cloud; 5 mm on the cluster side keeps the
  // noise of single pixels out of the score).
  float coarse_voxel = 0.01f;        // metres
  float score_voxel = 0.005f;        // metres
  std::vector<float> coarse_cutoffs = {0.03f, 0.015f};  // metres, ICP stages on the coarse cloud
  std::vector<float> fine_cutoffs = {0.006f};          // metres, ICP stages on the fine cloud
  int max_icp_points = 150;          // ICP uses at most this many points of each cloud (evenly strided); the score uses all
  int coarse_iterations = 5;         // per coarse stage
  int fine_iterations = 6;           // per fine stage
  float coarse_converged = 0.0005f;  // metres (and radians / 10 cm of lever): coarse stages stop earlier
  // A candidate whose coarse alignment leaves less than this share of the coarse points within
  // the last coarse cut-off is dropped before the fine stage (a wrong flip or a wrong model).
  float min_coarse_inliers = 0.7f;   // 0..1
  // Score: mean distance of the cluster's (fine) points to the model surface (point-to-plane
  // near the surface, point-to-point beyond 2 samples), each truncated at distance_cap.
  float distance_cap = 0.01f;        // metres
  // 1.5 mm (§4.2: 2 mm). The placements sweep's two remaining false recognitions (the 3 × 2 × 1.5
  // cm box as the 3 × 3 × 1.5 cm blob) passed coverage, outline and widths and scored 1.56 and
  // 1.72 mm; the first reports of all 119 correctly recognised placements scored ≤ 1.44 mm
  // (Kinect v2 at 0.95 m). sensor_scale raises it with the sensor's noise (1.19 σ_z).
  float max_mean_distance = 0.0015f; // metres
  // Coverage: share of the model's expected-visible points with a cluster point within
  // coverage_radius at the found pose.
  float coverage_radius = 0.004f;    // metres (the camera's pixel spacing on the table is ≈ 2.6 mm)
  // 0.85 (was 0.8): the 3 × 2 × 1.5 cm box passed 0.8 as the 3 × 3 × 1.5 cm model once its ICP
  // no longer diverged (placements, 30 trials: 6 of 11 → 0 of 11 as that model, recognition rate
  // unchanged at 119 of 120; correct unoccluded fits measured 0.98–1.00).
  float min_coverage = 0.85f;        // 0..1
  // Point-to-point refinement of the accepted model's candidates (x, y, yaw; pattern search on
  // the mean distance of the cluster's raw points to the nearest model sample, truncated at
  // distance_cap). The point-to-plane ICP and score above let a top-face point slide past the
  // edge of a flat top for free, so the yaw of a small box or blob rests on its few side
  // points: a 3 × 3 × 1.5 cm box came out 4–7° off. The point-to-point distance grows for
  // every point that leaves the model's outline. 0 steps: off.
  int refine_points = 400;           // raw cluster points used (evenly strided), at most
  float refine_yaw_step = 0.035f;    // radians (≈ 2°): first step, halved down to refine_min_yaw_step
  float refine_min_yaw_step = 0.002f;  // radians
  float refine_xy_step = 0.002f;     // metres: first step, halved with the yaw step
  int refine_max_evaluations = 120;  // cost evaluations per candidate, at most
  // Another yaw of the accepted model replaces the best-scoring one only when its point-to-point
  // cost is lower by more than this (metres): the yaws of a symmetric model cost the same, and
  // which of them is reported should not depend on noise.
  float refine_switch_margin = 0.0001f;
  // A model without rotational symmetry (ModelDatabase::symmetry_order 1): its refined
  // candidates are told apart by the mean truncated squared point-to-plane distance over up to
  // this many raw cluster points, truncated at discriminate_cap, the lowest winning (no margin:
  // no two of its yaws are the same answer).
  int discriminate_points = 1500;
  float discriminate_cap = 0.004f;   // metres
  // Outline: after the point-to-point refinement at most this share of the cluster's raw points
  // may lie farther than outlier_distance from the model surface (a cluster that sticks out of
  // the model: a 7 × 4 × 3 cm box passed for the rounded 6 × 4 × 3 one, its mean distance
  // diluted by the many points that do fit). 5 mm ≈ 4 σ of the depth noise at 95 cm.
  float outlier_distance = 0.005f;   // metres
  float max_outlier_share = 0.03f;   // 0..1 (correct fits measured ≤ 0.016)
  // Ambiguity: other candidate yaws of the accepted model within this much of its score.
  float ambiguity_margin = 0.0003f;  // metres of mean distance
  float distinct_yaw = 0.17f;        // radians (≈ 10°): closer yaws count as one alternative
  // Occlusion (occlusion_coverage.hpp), with the frame's depth image (recognize()'s `view`): a
  // cluster that something nearer the camera borders is occluded. Its footprint gates are
  // relaxed (occlusion.min_area_ratio, no min_extent_ratio), it gets round_yaw_steps more
  // candidates per model with the model's unseen part put under the occluder, and at every pose
  // coverage counts only the model points in view; the hidden ones also count for the aligned
  // widths. A cluster nothing borders is recognised exactly as without a view.
  OcclusionConfig occlusion;
};

struct RecognitionResult {
  bool found = false;
  int model = -1;                            // index into the database, -1 when not found
  Pose T_table_object = Pose::Identity();
  float score = 0;                           // mean distance cluster → model, metres
  float coverage = 0;                        // 0..1, expected-visible model points explained
  float outlier_share = 0;                   // 0..1, cluster points farther than outlier_distance from the model (refined pose)
  bool ambiguous = false;                    // another yaw scored within the margin (or symmetric): rotationally ambiguous
  bool symmetric = false;                    // the model is rotationally symmetric: every yaw fits (T_table_object's yaw is arbitrary)
  float extent_ratio = 0;                    // cluster / model width at the found pose, the smaller of the two axes
  float extent_ratio_max = 0;                // cluster / model width at the found pose, all its upper points, the larger of the two axes
  std::vector<float> yaw_alternatives;       // radians, table frame: the accepted yaw first, then the others within the margin
  int candidates = 0;                        // poses refined and scored (all models)
  bool occluded = false;                     // something nearer the camera borders the cluster (a view was given)
  float known_share = 1;                     // 0..1, the accepted pose's expected-visible model points in view (not hidden)
  std::string reason;                        // why not found (empty when found)
};

// Cluster points in the table frame (the table and everything below ~2.5 mm removed). `view`:
// the frame the cluster came from, for occlusion-tolerant coverage (RecognitionConfig::occlusion);
// null (or not usable): every expected-visible model point counts.
RecognitionResult recognize(const std::vector<Eigen::Vector3f>& cluster_table, const ModelDatabase& db,
                            const RecognitionConfig& cfg = {}, const DepthView* view = nullptr);

}  // namespace flowput::perception
