#pragma once
// A recorded BOP scene (io/bop_scene.hpp) played as a source, at its recorded timestamps in real
// time or as fast as asked. At its last frame the source is `ended` (or starts over, with loop);
// restart() plays it from the first frame again.
//
// A frame whose image is missing or corrupt on disk (a truncated recording) makes next() throw
// InputError naming the file; the source stays running and goes on with the following frame.
//
// Thread safety: next() and restart() from one thread; status() from any.
#include <filesystem>
#include <mutex>

#include "io/bop_scene.hpp"
#include "sensor/frame_source.hpp"
#include "sensor/pacer.hpp"

namespace flowput::sensor {

struct ReplaySourceConfig {
  bool real_time = true;  // pace frames at their recorded timestamps; false: as fast as next() is called
  bool loop = false;      // start over after the last frame instead of ending
};

class ReplaySource final : public FrameSource {
 public:
  // Throws InputError (BopScene::open's: the file and what is wrong) for a scene that cannot be
  // opened, or one with no frames.
  explicit ReplaySource(const std::filesystem::path& dir, ReplaySourceConfig cfg = {});

  bool next(SensorFrame& out) override;
  void restart() override;
  SourceStatus status() const override;
  std::string describe() const override { return "replay:" + scene_.dir().string(); }
  double frame_rate_hz() const override { return scene_.info().frame_rate_hz; }

  const BopScene& scene() const { return scene_; }
  size_t position() const { return position_; }  // index of the frame next() reads

 private:
  BopScene scene_;
  ReplaySourceConfig cfg_;
  std::optional<Pose> T_table_camera_;
  Pacer pacer_;
  double first_timestamp_ = 0;
  size_t position_ = 0;
  mutable std::mutex mutex_;  // guards status_
  SourceStatus status_;
};

}  // namespace flowput::sensor
