#pragma once
// The events the running system publishes, as plain values (the gRPC layer turns them into
// flowput.v1.Event). Table frame, metres, radians, seconds.
#include <cstdint>
#include <optional>
#include <string>

#include "core/pose.hpp"

namespace flowput::server {

// A tracked object in one frame.
struct ObjectInfo {
  int object_id = 0;          // perception's stable track id
  int model_id = 0;           // ModelRegistry id
  std::string model_name;
  Pose T_table_object = Pose::Identity();
  float confidence = 0;       // 0..1
  bool moving = false;
  bool ambiguous = false;
  bool held = false;          // lifted by a hand (perception::TrackedObject::held)
  // Fitted over the last poses (render::MotionEstimator, 0.15 s): what the projector output
  // predicts with. Not in the events' proto.
  Eigen::Vector3f velocity = Eigen::Vector3f::Zero();  // m/s, table frame
  float yaw_rate = 0;                                  // rad/s about the table's z axis
};

// One finger's contact (§4.4), from the touch module's tracker (touch/touch_tracker.hpp).
enum class TouchPhase { down, move, up };
const char* to_string(TouchPhase p);

struct TouchInfo {
  TouchPhase phase = TouchPhase::down;
  int touch_id = 0;                     // stable from down to up
  int body_id = 0;                      // the hand/arm it belongs to (stable while that body is seen)
  Eigen::Vector3f point_table = Eigen::Vector3f::Zero();   // smoothed contact point, table frame
  int object_id = 0;                    // the touched tracked object, 0 = the table
  int model_id = 0;                     // its ModelRegistry id, 0 = the table
  std::string model_name;               // empty on the table
  Eigen::Vector3f point_object = Eigen::Vector3f::Zero();  // smoothed, object frame (= point_table on the table)
  Eigen::Vector3f normal_table = Eigen::Vector3f::UnitZ(); // surface normal at the contact
  std::string region;                   // the touched region's name, empty = none
  bool has_finger = false;              // the finger's direction was measured (the arm is visible)
  Eigen::Vector3f finger_tip = Eigen::Vector3f::Zero();    // table frame
  Eigen::Vector3f finger_dir = Eigen::Vector3f::Zero();    // unit, base -> tip
  // The UI element under the touch and the touch in its content image's pixels (x right, y down
  // from the top-left pixel's centre). Filled by the element layer; empty / nullopt without one.
  std::string element_id;
  std::optional<Eigen::Vector2f> element_pixel;
};

// A UI element's new place after a layout update (the background thread), table frame.
struct ElementLayoutInfo {
  std::string element_id;
  Eigen::Vector2f centre = Eigen::Vector2f::Zero();  // metres
  float angle = 0;                       // radians about z
  float scale = 1;                       // share of the element's size
  bool visible = false;
  std::string status;                    // as Placement::status: placed, shrunk, pinned, hidden, rejected
  std::string reason;                    // why hidden / rejected / on bad surface
  std::uint64_t layout_update = 0;       // the layout update it comes from
};

enum class EventKind { object_recognised, object_moved, object_lost, touch, element_layout };
const char* to_string(EventKind k);
bool is_touch(EventKind k);
bool is_layout(EventKind k);
bool is_object(EventKind k);  // recognised, moved, lost

struct Event {
  std::uint64_t sequence = 0;           // set by EventBus::publish: 1, 2, 3, ...; 0 for a subscriber's initial state
  std::int64_t frame = 0;               // the pipeline's frame count
  double time_s = 0;                    // pipeline time of that frame
  std::int64_t frame_arrival_unix_ns = 0;  // system clock, when the frame came from the source
  std::int64_t publish_unix_ns = 0;        // system clock, set by EventBus::publish
  // System clock when perception and touch detection were done with the frame (the start of the
  // events step): the client's receive time minus this is the time above the pipeline.
  // Layout events: when the layout update was done.
  std::int64_t ready_unix_ns = 0;
  EventKind kind = EventKind::object_moved;
  ObjectInfo object;                    // object events
  std::string reason;                   // object_lost: why
  TouchInfo touch;                      // kind == touch
  ElementLayoutInfo layout;             // kind == element_layout
};

std::int64_t unix_now_ns();

}  // namespace flowput::server
