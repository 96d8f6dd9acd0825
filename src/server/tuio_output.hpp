#pragma once
// TUIO 1.1 output (issue 6): touches as /tuio/2Dcur cursors and tracked objects as /tuio/2Dobj
// objects, OSC bundles over UDP (liblo), so existing TUIO tabletop clients work with FlowPut
// unchanged. Built when liblo is found (FLOWPUT_HAVE_TUIO).
//
// It is a subscriber of the event bus with its own thread: the frame thread only queues events
// for it, so a slow or absent network never blocks the pipeline (if this thread ever falls behind
// by the bus's queue length it is dropped like any client and subscribes again with the current
// objects; cursors then restart).
//
// Per frame with events, one bundle per profile that changed: "source", "alive" (every session
// now), "set" (the sessions that changed in this frame), "fseq" (increasing by one per frame
// sent, from 1; both profiles share it). Without events, every keepalive_s a bundle per profile
// repeats alive and set for all sessions with fseq -1 (TUIO's "nothing new"), so that clients
// that missed a UDP packet catch up and none times out.
//
// Coordinates: x, y in 0..1 over the table area [x_min, x_max] × [y_min, y_max] (TuioConfig: by
// default the table map's extent, surface/table_grid.hpp; `--tuio HOST:PORT,x0,y0,x1,y1` or the
// config file's tuio.area set another; points outside it fall outside 0..1), TUIO's y pointing down from the far edge (table y = y_max is
// TUIO y = 0), as on a screen seen from the user's side. Angles: the object's yaw, clockwise in
// TUIO's y-down frame (a = -yaw mod 2π). Velocities in those units per second (X, Y), rotation
// in turns per second (A), accelerations the change of speed per second (m, r). Session ids:
// one counter over cursors and objects, from 1. Class id of an object: its model id.
//
// Thread safety: construct and destroy from one thread; counters from any.
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>

#include "server/runtime.hpp"
#include "server/tuio_config.hpp"

namespace flowput::server {

struct TuioStats {
  std::uint64_t bundles = 0, send_errors = 0, resubscribed = 0;
  std::int32_t fseq = 0;                  // the last frame sent
};

class TuioOutput {
 public:
  // Subscribes to `runtime` (with its current objects) and starts sending. Throws
  // InputError("--tuio ADDR", ...) for a target that is not host:port or an area that is empty.
  TuioOutput(Runtime& runtime, TuioConfig cfg);
  ~TuioOutput();
  TuioOutput(const TuioOutput&) = delete;
  TuioOutput& operator=(const TuioOutput&) = delete;

  void stop();  // idempotent
  TuioStats stats() const;
  const TuioConfig& config() const { return cfg_; }

  // TUIO's coordinates of a table point (see the file comment).
  Eigen::Vector2f normalised(const Eigen::Vector3f& p_table) const;

 private:
  struct Cursor {
    int session = 0;
    Eigen::Vector2f p = Eigen::Vector2f::Zero(), v = Eigen::Vector2f::Zero();
    float accel = 0;
    double t = 0;
  };
  struct Object {
    int session = 0, class_id = 0;
    Eigen::Vector2f p = Eigen::Vector2f::Zero(), v = Eigen::Vector2f::Zero();
    float angle = 0, turn_rate = 0, accel = 0, turn_accel = 0;
    double t = 0;
  };
  void run();
  void frame(const std::vector<Event>& events);
  void send_cursors(const std::vector<int>& changed, std::int32_t fseq);
  void send_objects(const std::vector<int>& changed, std::int32_t fseq);
  void send(void* bundle);

  Runtime& rt_;
  TuioConfig cfg_;
  void* address_ = nullptr;  // lo_address
  std::shared_ptr<Subscription> sub_;
  std::map<int, Cursor> cursors_;  // touch id -> cursor
  std::map<int, Object> objects_;  // object id -> object
  int next_session_ = 1;
  std::int32_t fseq_ = 0;
  std::atomic<std::uint64_t> bundles_{0}, send_errors_{0}, resubscribed_{0};
  std::atomic<std::int32_t> last_fseq_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace flowput::server
