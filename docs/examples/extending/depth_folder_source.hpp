#pragma once
// A frame source over a folder of 16-bit depth PNGs (0001.png, 0002.png, ... in name order, in
// millimetres) taken by one camera whose intrinsics and table pose the caller knows.
#include <algorithm>
#include <filesystem>
#include <mutex>
#include <vector>

#include "core/error.hpp"
#include "io/image_io.hpp"
#include "sensor/frame_source.hpp"

namespace example {
using namespace flowput;

class DepthFolderSource final : public sensor::FrameSource {
 public:
  DepthFolderSource(const std::filesystem::path& dir, CameraModel camera, Pose T_table_camera, double fps)
      : dir_(dir), camera_(camera), T_table_camera_(T_table_camera), fps_(fps) {
    if (!std::filesystem::is_directory(dir)) throw InputError(dir.string(), "not a folder");
    for (const auto& e : std::filesystem::directory_iterator(dir))
      if (e.path().extension() == ".png") files_.push_back(e.path());
    std::sort(files_.begin(), files_.end());
    if (files_.empty()) throw InputError(dir.string(), "no .png depth images in the folder");
  }

  bool next(sensor::SensorFrame& out) override {
    std::lock_guard lock(mutex_);  // status() may be called from any thread
    if (status_.state != sensor::SourceState::running) return false;
    if (status_.frames + status_.bad_frames >= static_cast<std::int64_t>(files_.size())) {
      status_.state = sensor::SourceState::ended;
      status_.reason = dir_.string() + " ended after its " + std::to_string(files_.size()) + " images";
      return false;
    }
    const auto& file = files_[static_cast<size_t>(status_.frames + status_.bad_frames)];
    try {
      out.depth = read_depth_png(file.string(), 1.0);  // throws InputError naming the file
    } catch (const InputError& e) {
      ++status_.bad_frames;  // skip it: the next call reads the next image
      status_.last_error = e.what();
      throw;
    }
    out.index = status_.frames++;
    out.timestamp_s = static_cast<double>(out.index) / fps_;
    out.camera = camera_;
    out.T_table_camera = T_table_camera_;
    out.color = {};
    out.ir = {};
    return true;
  }
  void restart() override {
    std::lock_guard lock(mutex_);
    status_ = {};
  }
  sensor::SourceStatus status() const override {
    std::lock_guard lock(mutex_);
    return status_;
  }
  std::string describe() const override { return "depthdir:" + dir_.string(); }
  double frame_rate_hz() const override { return fps_; }

 private:
  std::filesystem::path dir_;
  std::vector<std::filesystem::path> files_;
  CameraModel camera_;
  Pose T_table_camera_;
  double fps_;
  mutable std::mutex mutex_;
  sensor::SourceStatus status_;
};

}  // namespace example
