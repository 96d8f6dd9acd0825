#pragma once
// Scoring tracked poses against ground truth with the paper's success criterion (§8.2): a trial
// succeeds when tracking is never lost after the object was first recognised and the pose never
// differs from the truth by more than 3 mm along any axis or 5° (here: the angle of the relative
// rotation, which bounds every per-axis angle). A model that is its own image under a turn about
// its vertical axis (a square box under 90°, a cylinder under any angle) is scored against the
// symmetric copy of the truth nearest the estimate: such a turn is not an error.
#include <map>
#include <string>
#include <vector>

#include "core/pose.hpp"

namespace flowput::perception {

// A model's rotational symmetry about its vertical (object z) axis, as recognition measures it
// (ModelDatabase::symmetry_order, symmetry_axis).
struct ModelSymmetry {
  int order = 1;                                    // turns by 2π / order map it onto itself; 0: any turn; 1: none
  Eigen::Vector2f axis = Eigen::Vector2f::Zero();   // object frame: where that axis crosses z = 0
};

struct TrackEvalCriteria {
  float max_translation_axis = 0.003f;  // metres, along each axis of the table frame (§8.2: 3 mm)
  float max_rotation = 0.0873f;         // radians (§8.2: 5°)
  float min_visible_share = 0.3f;       // frames where less of the object is visible do not count
  std::map<std::string, ModelSymmetry> symmetry;  // by model name; a model not listed has none
};

// The truth turned about the model's symmetry axis into the copy nearest `estimate` (the least
// rotation between them; for order 0 the turn that cancels the relative yaw). `truth` itself when
// the model has no symmetry. Throws std::invalid_argument for a negative order.
Pose nearest_symmetric_pose(const Pose& estimate, const Pose& truth, const ModelSymmetry& symmetry);

// One object's truth in one frame.
struct GtPose {
  int frame = 0;
  std::string model;
  Pose T_table_object = Pose::Identity();
  float visible_share = 1;
};

// One reported object in one frame; `tracked` false for a track reported as lost.
struct EstimatedPose {
  int frame = 0;
  std::string model;
  int id = 0;
  Pose T_table_object = Pose::Identity();
  bool tracked = true;
};

struct ObjectTrackEval {
  std::string model;
  int gt_index = 0;                 // which ground-truth object (in order of first appearance)
  int first_visible_frame = -1;     // first frame where it is visible enough to count
  int recognised_frame = -1;        // first frame with an estimate within the criterion, -1 never
  int frames_counted = 0;           // frames from recognition on where it is visible enough
  int frames_within = 0;            // of those, with an estimate within the criterion
  int frames_lost = 0;              // of those, with no estimate of its model near it
  float translation_median = 0, translation_p95 = 0, translation_max = 0;  // metres, Euclidean
  float rotation_median = 0, rotation_p95 = 0, rotation_max = 0;           // radians
  bool success = false;             // recognised, and every counted frame within the criterion
  int latency_frames() const { return recognised_frame < 0 ? -1 : recognised_frame - first_visible_frame; }
};

// `gt` and `estimates` in any order. An estimate is matched to the ground-truth object of the same
// model whose position is nearest (within 5 cm).
std::vector<ObjectTrackEval> evaluate_tracking(const std::vector<GtPose>& gt, const std::vector<EstimatedPose>& estimates,
                                               const TrackEvalCriteria& criteria = {});

}  // namespace flowput::perception
