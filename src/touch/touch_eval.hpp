#pragma once
// Touch events scored against contact ground truth (the simulator's, or an annotated recording):
// detection rate, false touches, latency from contact to down and from lift-off to up, and the
// position error per surface type (§8.3, Table 4 — which could only measure repeatability; with
// ground truth this measures accuracy too).
//
//  - A ground-truth touch is a run of consecutive frames in which one hand's fingertip touches.
//  - A tracked touch (one touch id, down … up) detects it when its down falls between
//    `early_frames` before the contact (or earlier, while the fingertip was within `early_gap` of
//    the surface, when the records carry that gap) and the contact's last frame, within
//    match_radius of the contact point. Each tracked touch detects at most one ground-truth touch; tracked touches
//    that detect none are false touches.
//  - Region naming of a detected touch: the region its down event named against the region of
//    the contact's first frame; scored where either is non-empty.
//  - Position error of a detected touch: the mean over its frames in contact of reported − true
//    (table frame); per surface type, the mean and the standard deviation of those over touches.
// Pure computation.
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace flowput::touch {

struct GtContactRecord {
  int frame = 0;
  int hand = 0;
  bool touching = false;
  std::string surface_type;                 // what to group by: "table", "side (frontal)", "convex", ...
  Eigen::Vector3f point_table = Eigen::Vector3f::Zero();
  std::string region;                       // the touch region the contact lies in, "" = none
  // Metres between the fingertip and the surface along the surface's normal in this frame
  // (approaching or touching), negative when not known. Only TouchEvalConfig::early_gap uses it.
  float gap = -1;
};

struct EventRecord {
  int frame = 0;
  int touch_id = 0;
  std::string phase;                        // down, move, up
  Eigen::Vector3f position_table = Eigen::Vector3f::Zero();
  std::string region;                       // the region the event named, "" = none
};

struct TouchEvalConfig {
  int early_frames = 3;                     // a down this many frames before contact still counts
  // Metres: a down earlier than that still counts when, at the down's frame, the same hand's
  // record (same surface type) puts its fingertip no farther than this from the surface (its
  // `gap`). A finger coming in at 20° is within 7 mm of the surface 4 frames before the contact
  // (the simulator's 6 cm approach over 0.35 s); a down there is the touch, early, not a false
  // touch. 0: frames only.
  float early_gap = 0;
  float match_radius = 0.03f;               // metres between a down and the contact point
};

struct SurfaceScore {
  int touches = 0, detected = 0;
  std::vector<int> latency_down, latency_up;   // frames, per detected touch (up: only where an up came)
  std::vector<Eigen::Vector3f> errors;         // metres, per detected touch (mean over its frames)
  // Region naming: detected touches whose contact lies in a region or whose down event named
  // one, and of those the ones whose down named the contact's region.
  int region_touches = 0, region_correct = 0;
  Eigen::Vector3f mean_error() const;          // metres per axis
  Eigen::Vector3f sigma() const;               // metres per axis (sample standard deviation)
};

struct TouchEvalResult {
  std::map<std::string, SurfaceScore> surfaces;
  int touches = 0, detected = 0, false_touches = 0, tracked_touches = 0;
  int region_touches = 0, region_correct = 0;  // over all surfaces (SurfaceScore)
  std::vector<int> false_touch_frames;         // down frames of the false touches
  std::vector<int> false_touch_ids;            // their touch ids (same order)
};

TouchEvalResult evaluate_touches(const std::vector<GtContactRecord>& gt, const std::vector<EventRecord>& events,
                                 const TouchEvalConfig& cfg = {});

// The median of values (0 for none).
double median_of(std::vector<int> values);

}  // namespace flowput::touch
