#pragma once
// The events the running system publishes, as plain values (the gRPC layer turns them into
// flowput.v1.Event). Table frame, metres, radians, seconds.
#include <cstdint>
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
};

enum class EventKind { object_recognised, object_moved, object_lost };
const char* to_string(EventKind k);

struct Event {
  std::uint64_t sequence = 0;           // set by EventBus::publish: 1, 2, 3, ...; 0 for a subscriber's initial state
  std::int64_t frame = 0;               // the pipeline's frame count
  double time_s = 0;                    // pipeline time of that frame
  std::int64_t frame_arrival_unix_ns = 0;  // system clock, when the frame came from the source
  std::int64_t publish_unix_ns = 0;        // system clock, set by EventBus::publish
  EventKind kind = EventKind::object_moved;
  ObjectInfo object;
  std::string reason;                   // object_lost: why
};

std::int64_t unix_now_ns();

}  // namespace flowput::server
