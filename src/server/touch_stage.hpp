#pragma once
// The touch module in the running system (§4.4, issue 6): after perception, the frame's body
// clusters are searched for contacts with the table and with the tracked objects (tops and
// sides), the touch tracker turns them into touches with stable ids (hysteresis, One-Euro
// smoothing), and a touch on a model is named by that model's touch regions. The result is one
// TouchInfo per touch event, ready for the event bus.
//
// Not thread-safe: the frame thread owns it (like perception).
#include <map>
#include <vector>

#include "core/camera_model.hpp"
#include "perception/pipeline.hpp"
#include "server/event.hpp"
#include "touch/touch_contacts.hpp"
#include "touch/touch_regions.hpp"
#include "touch/touch_tracker.hpp"

namespace flowput::server {

struct TouchStageConfig {
  touch::ContactConfig contacts;     // touch/touch_contacts.hpp (its σ table: the camera's depth noise)
  touch::TouchTrackerConfig tracker; // touch/touch_tracker.hpp
};

struct TouchFrame {
  std::vector<TouchInfo> touches;    // this frame's events: ups first, then downs and moves
  double touch_ms = 0;               // contacts + tracking + regions, wall time
  int contacts = 0;                  // contact candidates found (pressed or hovering)
};

class TouchStage {
 public:
  explicit TouchStage(TouchStageConfig cfg = {});

  // Where the camera is (call when perception is made for a camera).
  void set_camera(const CameraModel& camera, const Pose& T_table_camera);
  // The touch regions of a registered model (ModelRegistry id); replaces earlier ones.
  void set_regions(int model_id, touch::RegionSet regions);

  // One frame: `db_model_ids` maps perception's model indices to registry ids.
  TouchFrame process(const perception::FrameResult& frame, const perception::ModelDatabase& db, const std::vector<int>& db_model_ids,
                     double time_s);

  int active_touches() const { return tracker_.active_touches(); }

 private:
  TouchInfo info(const touch::TouchEvent& e, const std::vector<int>& db_model_ids) const;

  TouchStageConfig cfg_;
  touch::ContactCamera camera_;
  touch::TouchTracker tracker_;
  std::map<int, touch::RegionSet> regions_;  // model id -> its regions
};

}  // namespace flowput::server
