#include "web/recorder.hpp"

#include <algorithm>
#include <cctype>

#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "sensor/sim_source.hpp"
#include "server/runtime.hpp"
#include "web/json_api.hpp"

namespace flowput::web {

namespace {

bool plain_name(const std::string& s) {
  if (s.empty() || s.size() > 64 || s == "." || s == "..") return false;
  for (const char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-')) return false;
  return true;
}

}  // namespace

Recorder::Recorder(RecorderConfig cfg, BopSceneInfo base) : cfg_(std::move(cfg)), base_(std::move(base)) {
  thread_ = std::thread([this] { loop(); });
}

Recorder::~Recorder() {
  stop();
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

RecordingReport Recorder::start(const std::string& name, double max_seconds) {
  if (cfg_.dir.empty())
    throw MessageError("FAILED_PRECONDITION", "recording is off: start the server with --record-dir DIR (recordings go to DIR/NAME)");
  if (!plain_name(name)) throw MessageError("INVALID_ARGUMENT", "record.name must be 1..64 characters of [A-Za-z0-9_.-], got '" + name + "'");
  std::unique_lock lock(mutex_);
  if (active_ || writer_busy_ || writer_) throw MessageError("FAILED_PRECONDITION", "a recording is running ('" + report_.name + "'): stop it first");
  const std::filesystem::path dir = cfg_.dir / name;
  if (std::filesystem::exists(dir)) throw MessageError("ALREADY_EXISTS", "record.name: " + dir.string() + " exists");
  BopSceneInfo info = base_;
  info.depth_camera = {};  // from the first frame
  if (last_T_table_camera_) info.T_camera_table = last_T_table_camera_->inverse();  // the table where the server has it now
  try {
    writer_ = std::make_unique<BopSceneWriter>(dir, info);
  } catch (const std::exception& e) {
    throw MessageError("FAILED_PRECONDITION", std::string("record: ") + e.what());
  }
  report_ = {};
  report_.recording = true;
  report_.name = name;
  report_.directory = dir.string();
  limit_s_ = max_seconds > 0 ? std::min(max_seconds, cfg_.max_seconds) : cfg_.max_seconds;
  first_t_ = -1;
  stop_requested_ = false;
  active_ = true;
  return report_;
}

RecordingReport Recorder::stop() {
  std::unique_lock lock(mutex_);
  if (!active_ && !writer_busy_ && !writer_) return report_;
  stop_requested_ = true;
  active_ = false;  // no frame is queued from here on
  cv_.notify_all();
  cv_.wait(lock, [&] { return !writer_ && !writer_busy_; });
  return report_;
}

RecordingReport Recorder::report() const {
  std::lock_guard lock(mutex_);
  return report_;
}

void Recorder::offer(const sensor::SensorFrame& f, const Pose& T_table_camera) {
  std::lock_guard lock(mutex_);
  last_T_table_camera_ = T_table_camera;
  if (!active_) return;
  if (first_t_ < 0) first_t_ = f.timestamp_s;
  if (f.timestamp_s - first_t_ > limit_s_) {
    active_ = false;  // the limit: the writer finishes the scene
    stop_requested_ = true;
    cv_.notify_all();
    return;
  }
  if (queue_.size() >= cfg_.max_queued_frames) {
    ++report_.frames_dropped;
    return;
  }
  queue_.push_back({f, T_table_camera});
  cv_.notify_all();
}

void Recorder::loop() {
  std::unique_lock lock(mutex_);
  while (true) {
    cv_.wait(lock, [&] { return quit_ || !queue_.empty() || (stop_requested_ && writer_); });
    if (quit_ && queue_.empty()) return;
    if (!queue_.empty()) {
      Queued q = std::move(queue_.front());
      queue_.pop_front();
      if (!writer_) continue;
      writer_busy_ = true;
      BopFrame bf;
      bf.image_id = static_cast<int>(report_.frames_written + report_.frames_dropped);
      bf.timestamp_s = q.frame.timestamp_s;
      bf.camera = q.frame.camera;
      bf.T_camera_world = q.T_table_camera.inverse();
      bf.depth = std::move(q.frame.depth);
      bf.rgb = std::move(q.frame.color);
      bf.ir = std::move(q.frame.ir);
      const double t = q.frame.timestamp_s;
      lock.unlock();
      std::string error;
      try {
        writer_->write(bf);
      } catch (const std::exception& e) {
        error = e.what();
      }
      lock.lock();
      writer_busy_ = false;
      if (error.empty()) {
        ++report_.frames_written;
        report_.seconds = t - first_t_;
      } else {
        report_.error = "writing frame " + std::to_string(bf.image_id) + " failed: " + error;
        active_ = false;
        stop_requested_ = true;
        queue_.clear();
      }
      continue;
    }
    if (stop_requested_ && writer_) finish_locked(lock);
  }
}

// The queue is empty and no frame comes: the scene completed (the frames before a failed write
// kept), the writer gone.
void Recorder::finish_locked(std::unique_lock<std::mutex>& lock) {
  std::unique_ptr<BopSceneWriter> w = std::move(writer_);
  writer_busy_ = true;
  lock.unlock();
  std::string error;
  try {
    w->finish();
  } catch (const std::exception& e) {
    error = std::string("completing the scene failed: ") + e.what();
  }
  w.reset();
  lock.lock();
  writer_busy_ = false;
  if (!error.empty() && report_.error.empty()) report_.error = error;
  report_.recording = false;
  stop_requested_ = false;
  cv_.notify_all();
}

BopSceneInfo recording_info(const server::Runtime& rt) {
  BopSceneInfo info;
  if (const sensor::SimSource* sim = rt.sim_source()) info = sim->simulator().scene_info();
  info.objects.clear();  // the recording has no ground truth of its own
  const server::RuntimeStatus st = rt.status();
  info.scenario = st.source.description;
  info.frame_rate_hz = st.source.nominal_frame_rate_hz > 0 ? st.source.nominal_frame_rate_hz : 30;
  if (const auto& projector = rt.config().background.projector) {
    info.projector = projector->model;
    info.T_table_projector = projector->T_table_projector;
  }
  return info;
}

std::string recording_json(const RecordingReport& r) {
  nlohmann::json j = {{"recording", r.recording},         {"name", r.name},
                      {"directory", r.directory},         {"frames_written", r.frames_written},
                      {"frames_dropped", r.frames_dropped}, {"seconds", r.seconds},
                      {"error", r.error}};
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace flowput::web
