#pragma once
// A FrameSource decorator that injects the faults real cameras have, on a plan, so that the code
// downstream (the server, calibration, recording) can be tested against them on the simulator or a
// replay:
//
//  - lost frames: for each camera frame in a [first, last] range next() throws SourceLost (the
//    camera vanished, e.g. its cable was pulled, and comes back after `last`). A SourceLost is an
//    InputError, so a caller that treats "one bad frame" as recoverable (the server) keeps going,
//    and a caller that must not go on with a gap (calibration, recording) can tell it apart.
//  - dropped frames: camera frames that never arrive; next() silently delivers the one after;
//  - unpaired frames (a constructor argument): frames delivered without their colour and IR
//    images (a live camera's colour or IR frame that was dropped or came too late to pair with
//    its depth frame: the OpenNI2 source delivers such a depth frame alone);
//  - covered frames (a constructor argument beside the plan): a hand or a lens cap over the
//    camera: the frame arrives with no depth (every pixel 0, as a time-of-flight camera measures
//    nothing that close) and dark colour and IR.
//
// Frame numbers in the plan count the camera's frames (the inner source's frames, delivered or
// not) from 0 at construction or restart(). A lost or dropped frame is taken from the inner source
// and thrown away, so the inner clock goes on as a real camera's would: the delivered frames keep
// the inner timestamps (a drop shows as a gap), while SensorFrame::index counts the frames this
// source delivered (the FrameSource contract). restart() restarts the inner source and the plan.
//
// While frames are lost the state stays `running` (the camera is expected back) with
// status().last_error naming the frame; status().bad_frames counts the inner source's bad frames
// plus the lost ones.
//
// Thread safety: next() and restart() from one thread; status() from any.
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "core/error.hpp"
#include "sensor/frame_source.hpp"

namespace flowput::sensor {

// The camera stopped delivering (unplugged, powered off): thrown by next() for each frame it is
// away. `where` is the source's describe().
class SourceLost : public InputError {
 public:
  using InputError::InputError;
};

struct FaultPlan {
  std::vector<std::pair<int, int>> lost_frames;  // [first, last] camera-frame ranges (inclusive) where next() throws SourceLost
  std::vector<int> dropped_frames;               // camera frames silently skipped
};

class FaultSource final : public FrameSource {
 public:
  // `covered_frames`, `unpaired_frames`: [first, last] camera-frame ranges delivered covered, or
  // without colour and IR. Throws std::invalid_argument for a null inner source, a range with
  // first > last or a negative frame number.
  FaultSource(std::unique_ptr<FrameSource> inner, FaultPlan plan, std::vector<std::pair<int, int>> covered_frames = {},
              std::vector<std::pair<int, int>> unpaired_frames = {});

  bool next(SensorFrame& out) override;
  void restart() override;
  SourceStatus status() const override;
  std::string describe() const override { return inner_->describe(); }
  double frame_rate_hz() const override { return inner_->frame_rate_hz(); }

  FrameSource& inner() { return *inner_; }
  const FrameSource& inner() const { return *inner_; }
  const FaultPlan& plan() const { return plan_; }
  // Camera frames taken from the inner source since the (re)start, delivered or not.
  std::int64_t camera_frames() const;

 private:
  bool is_lost(std::int64_t frame) const;
  bool is_dropped(std::int64_t frame) const;
  bool is_covered(std::int64_t frame) const;
  bool is_unpaired(std::int64_t frame) const;

  std::unique_ptr<FrameSource> inner_;
  FaultPlan plan_;
  std::vector<std::pair<int, int>> covered_;
  std::vector<std::pair<int, int>> unpaired_;
  SensorFrame scratch_;           // where lost and dropped frames go
  mutable std::mutex mutex_;      // guards the counters and last_error_
  std::int64_t camera_frame_ = 0;  // the next camera frame's number
  std::int64_t delivered_ = 0;
  std::int64_t lost_ = 0;
  std::string last_error_;        // the last lost frame, or the inner source's last bad frame
};

// A source owned elsewhere (e.g. a virtual rig's camera), for wrapping in a FaultSource, which
// takes ownership of what it wraps: every call goes to the borrowed source.
class BorrowedSource final : public FrameSource {
 public:
  explicit BorrowedSource(FrameSource& s) : s_(s) {}
  bool next(SensorFrame& out) override { return s_.next(out); }
  void restart() override { s_.restart(); }
  SourceStatus status() const override { return s_.status(); }
  std::string describe() const override { return s_.describe(); }
  double frame_rate_hz() const override { return s_.frame_rate_hz(); }

 private:
  FrameSource& s_;
};

}  // namespace flowput::sensor
