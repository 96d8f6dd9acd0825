#pragma once
// Point-to-plane ICP of scene points (table frame) onto an object model's tracking cloud, from an
// initial pose (§4.3). Correspondences farther than the cut-off are ignored, so hands and
// occluders do not pull the pose (the paper: 2.5 cm); a schedule of shrinking cut-offs
// (coarse to fine) widens the basin of convergence for fast motion.
//
// `planar` restricts the update to what an object resting on the table can do: a translation in
// x, y and a rotation about the table's z axis.
#include <vector>

#include "core/point_set.hpp"
#include "core/pose.hpp"
#include "perception/object_model.hpp"

namespace flowput::perception {

struct IcpConfig {
  std::vector<float> cutoffs = {0.025f};  // metres, one stage per entry, in order
  int max_iterations_per_stage = 15;
  float converged_translation = 1e-4f;    // metres: stop a stage when an update is smaller...
  float converged_rotation = 1e-4f;       // radians: ...in both translation and rotation
  // Metres; > 0: the rotation has converged when the turn moves the model's rim (its farthest
  // sample from the object's origin) by less than this, instead of converged_rotation (1e-4 rad
  // is 5 µm on a 5 cm rim). 0 = off.
  float converged_rim = 0;
  bool planar = false;                    // 3 DoF on the table (x, y, yaw) instead of 6
  // Robust kernel on the point-to-plane residual in the last stage: Tukey's biweight with this
  // scale (metres; 0 = off, plain least squares within the cut-off).
  float tukey_scale = 0;
  // Planar only: the last stage minimises the point-to-point distance in the table plane instead
  // of the point-to-plane one (with the kernel above on that distance when it is on). A flat top
  // constrains only z point-to-plane; point-to-point, the scene points beyond the model's outline
  // pull it back, so the footprint's edges fix x, y and the yaw of a small object.
  bool point_to_point_last = false;
  // 6 DoF only: PointToPlaneConfig::degenerate_ratio of the point-to-plane core
  // (point_to_plane.hpp): directions of the update whose information is at most this share of the
  // best-constrained one are left unchanged instead of solved for (the held box of carry_in seen
  // mostly by its flat top: eigenvalues of 1e-15 against 600).
  float degenerate_ratio = 1e-6f;
  // Correspondences of the iterations (not of the final statistics, which always use
  // ObjectModel::nearest_fast): false, the nearest tracking sample (nearest_fast: the grid's sample
  // and a walk to the nearest); true, the grid's sample alone (ObjectModel::grid_sample: the
  // sample nearest to the centre of the point's 2 mm cell, a k-d tree query off the grid).
  // Point-to-plane, any sample of the face beside the point gives the same residual, and the grid's
  // sample is one (it can be another face's within a cell of an edge); the walk cost ≈ 3/4 of a
  // tracking frame's ICP (docs/PERCEPTION.md, "Tracking (ICP)"). The point-to-point stage
  // (point_to_point_last) always walks: its residual is to the sample itself. Off by default and
  // in the tracker: on, tracking's ICP took 3.2 M instead of 7.1 M instructions a frame, but five
  // accuracy tests (held and carried objects, copies of one model, a touched block) missed their
  // bounds by small margins; near edges the grid's sample is up to 1.2 mm (p99) off the nearest.
  bool grid_correspondences = false;
  // The final inlier statistics (IcpResult's inliers, RMS, share): one more pass of look-ups over
  // the scene points at the final pose. Off for a caller that only takes the pose (the tracker's
  // coarse stages); then those fields stay 0.
  bool final_statistics = true;

  // Motion prior (planar only): a Gaussian around T_prior (the tracker's motion prediction),
  // weighed against the points as information — the points' ΣJJᵀ / noise_sigma² against 1/σ² of
  // the prior, i.e. a MAP estimate. Where the visible points pin the pose down (most frames) the
  // prior moves it by a fraction of a millimetre; in the directions they leave weak (a small
  // visible strip of an occluded object seen from straight above, the yaw of a square top) the
  // pose stays near the prediction instead of drifting with the noise. No prior: sigmas ≤ 0.
  bool use_prior = false;
  Pose T_prior = Pose::Identity();
  float prior_yaw_sigma = 0;              // radians
  float prior_translation_sigma = 0;      // metres, of the object's origin in x and y
  float noise_sigma = 0.0015f;            // metres: point-to-plane noise of one scene point
};

struct IcpResult {
  Pose T_table_object = Pose::Identity();
  bool converged = false;   // the last stage converged before max_iterations_per_stage
  int iterations = 0;       // in all stages
  int inliers = 0;          // scene points within the last cut-off at the final pose
  float inlier_rms = 0;     // metres, point-to-point distance of those inliers
  float inlier_rms_trimmed = 0;  // metres, the same over the closest 90 % of them (flying pixels at depth edges left out)
  float inlier_share = 0;   // inliers / scene points
  // Planar: the points' information on the yaw (ΣJJᵀ's Schur complement for ω_z, m²) at the last
  // iteration, the prior left out: how well the visible points alone fix the yaw.
  float yaw_information = 0;
};

IcpResult align_icp(const std::vector<Eigen::Vector3f>& scene_table, const ObjectModel& model, const Pose& T_table_object_initial,
                    const IcpConfig& cfg = {});

}  // namespace flowput::perception
