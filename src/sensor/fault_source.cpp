#include "sensor/fault_source.hpp"

#include <algorithm>
#include <stdexcept>

namespace flowput::sensor {

FaultSource::FaultSource(std::unique_ptr<FrameSource> inner, FaultPlan plan, std::vector<std::pair<int, int>> covered_frames,
                         std::vector<std::pair<int, int>> unpaired_frames)
    : inner_(std::move(inner)), plan_(std::move(plan)), covered_(std::move(covered_frames)), unpaired_(std::move(unpaired_frames)) {
  if (!inner_) throw std::invalid_argument("FaultSource: no inner source");
  for (const auto* ranges : {&plan_.lost_frames, &covered_, &unpaired_})
    for (const auto& [first, last] : *ranges) {
      if (first < 0 || last < first)
        throw std::invalid_argument("FaultSource: range [" + std::to_string(first) + ", " + std::to_string(last) + "] is not a range of frame numbers");
    }
  for (int f : plan_.dropped_frames) {
    if (f < 0) throw std::invalid_argument("FaultSource: dropped frame " + std::to_string(f) + " is negative");
  }
}


namespace {
bool in_ranges(const std::vector<std::pair<int, int>>& ranges, std::int64_t frame) {
  return std::any_of(ranges.begin(), ranges.end(), [&](const auto& r) { return frame >= r.first && frame <= r.second; });
}

// What a camera with a hand over its lens delivers.
void cover(SensorFrame& f) {
  std::fill(f.depth.data.begin(), f.depth.data.end(), 0.f);
  std::fill(f.color.data.begin(), f.color.data.end(), Rgb8{3, 3, 3});
  std::fill(f.ir.data.begin(), f.ir.data.end(), std::uint16_t{0});
}
}  // namespace

bool FaultSource::is_lost(std::int64_t frame) const { return in_ranges(plan_.lost_frames, frame); }
bool FaultSource::is_covered(std::int64_t frame) const { return in_ranges(covered_, frame); }
bool FaultSource::is_unpaired(std::int64_t frame) const { return in_ranges(unpaired_, frame); }

bool FaultSource::is_dropped(std::int64_t frame) const {
  return std::find(plan_.dropped_frames.begin(), plan_.dropped_frames.end(), frame) != plan_.dropped_frames.end();
}

bool FaultSource::next(SensorFrame& out) {
  for (;;) {
    std::int64_t frame = 0;
    {
      std::lock_guard lock(mutex_);
      frame = camera_frame_++;  // the inner source is positioned after this frame whatever happens
    }
    const bool lost = is_lost(frame);
    const bool dropped = !lost && is_dropped(frame);
    bool got = false;
    try {
      got = inner_->next(lost || dropped ? scratch_ : out);
    } catch (const InputError& e) {
      std::lock_guard lock(mutex_);
      last_error_ = e.what();
      throw;
    }
    if (!got) {
      std::lock_guard lock(mutex_);
      --camera_frame_;  // nothing was taken
      return false;
    }
    if (lost) {
      const std::string what = "camera lost: no frame " + std::to_string(frame) + " (injected fault)";
      {
        std::lock_guard lock(mutex_);
        ++lost_;
        last_error_ = describe() + ": " + what;
      }
      throw SourceLost(describe(), what);
    }
    if (dropped) continue;
    if (is_covered(frame)) cover(out);
    if (is_unpaired(frame)) {
      out.color = {};
      out.ir = {};
    }
    std::lock_guard lock(mutex_);
    out.index = delivered_++;
    return true;
  }
}

void FaultSource::restart() {
  inner_->restart();
  std::lock_guard lock(mutex_);
  camera_frame_ = 0;
  delivered_ = 0;
  lost_ = 0;
  last_error_.clear();
}

SourceStatus FaultSource::status() const {
  SourceStatus s = inner_->status();
  std::lock_guard lock(mutex_);
  s.frames = delivered_;
  s.bad_frames += lost_;
  if (!last_error_.empty()) s.last_error = last_error_;
  return s;
}

std::int64_t FaultSource::camera_frames() const {
  std::lock_guard lock(mutex_);
  return camera_frame_;
}

}  // namespace flowput::sensor
