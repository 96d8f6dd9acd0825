#include "sensor/replay_source.hpp"

#include "core/error.hpp"

namespace flowput::sensor {

ReplaySource::ReplaySource(const std::filesystem::path& dir, ReplaySourceConfig cfg) : scene_(BopScene::open(dir)), cfg_(cfg) {
  if (scene_.num_frames() == 0) throw InputError(dir.string(), "the recording has no frames");
  // flowput_scene.json names the table; a plain BOP scene does not (identity = unknown).
  if (!scene_.info().T_camera_table.isApprox(Pose::Identity())) T_table_camera_ = scene_.info().T_camera_table.inverse();
  restart();
}

void ReplaySource::restart() {
  position_ = 0;
  pacer_.reset();
  first_timestamp_ = 0;
  std::lock_guard lock(mutex_);
  status_ = {};
}

bool ReplaySource::next(SensorFrame& out) {
  {
    std::lock_guard lock(mutex_);
    if (status_.state != SourceState::running) return false;
    if (position_ >= scene_.num_frames()) {
      if (!cfg_.loop) {
        status_.state = SourceState::ended;
        status_.reason = "the recording " + scene_.dir().string() + " ended after its " + std::to_string(scene_.num_frames()) + " frames";
        return false;
      }
      position_ = 0;
      pacer_.reset();
    }
  }
  const size_t index = position_++;
  BopFrame f;
  try {
    f = scene_.read_frame(index);
  } catch (const InputError& e) {
    std::lock_guard lock(mutex_);
    status_.last_error = e.what();
    ++status_.bad_frames;
    throw;
  }
  if (index == 0) first_timestamp_ = f.timestamp_s;
  const double t = f.timestamp_s - first_timestamp_;
  if (cfg_.real_time) pacer_.wait_until(t);
  out.index = static_cast<std::int64_t>(index);
  out.timestamp_s = t;
  out.camera = f.camera;
  out.T_table_camera = T_table_camera_;
  out.depth = std::move(f.depth);
  out.color = std::move(f.rgb);
  out.ir = std::move(f.ir);
  std::lock_guard lock(mutex_);
  ++status_.frames;
  return true;
}

SourceStatus ReplaySource::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

}  // namespace flowput::sensor
