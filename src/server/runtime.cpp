#include "server/runtime.hpp"
#include "server/thread_priority.hpp"

#include <algorithm>
#include <cmath>

#include "core/camera_check.hpp"
#include "core/depth_cloud.hpp"
#include "core/error.hpp"
#include "perception/table_plane.hpp"
#include "sensor/sim_source.hpp"
#include "server/request_error.hpp"

namespace flowput::server {

using Clock = std::chrono::steady_clock;

// The latest frame from the capture thread, and the restart handshake with it.
struct Runtime::Slot {
  std::mutex mutex;
  std::condition_variable cv;
  sensor::SensorFrame frame;
  bool full = false;
  std::int64_t arrival_unix_ns = 0;
  Clock::time_point arrival;
  bool restart_requested = false;
  std::uint64_t restarts_done = 0;
  std::string restart_error;
};

Runtime::Runtime(std::unique_ptr<sensor::FrameSource> source, ServerConfig cfg, std::filesystem::path state_file)
    : cfg_(std::move(cfg)),
      source_(std::move(source)),
      sim_(dynamic_cast<sensor::SimSource*>(source_.get())),
      state_file_name_(state_file.string()),
      registry_(std::move(state_file), cfg_.models),
      bus_(cfg_.events),
      scene_(std::make_unique<SceneState>(cfg_.background.grid, cfg_.scene)),
      worker_(std::make_unique<LayoutWorker>(*scene_, cfg_.background)),
      touch_(cfg_.touch),
      slot_(std::make_unique<Slot>()) {
  if (!cfg_.viewers.empty()) scene_->set_viewers(cfg_.viewers);
  if (const std::vector<layout::Viewer> kept = registry_.viewers(); !kept.empty()) {
    try {
      scene_->set_viewers(kept);
    } catch (const std::exception& e) {  // RequestError from the checks
      throw InputError(state_file_name_, std::string("the viewers kept there are refused: ") + e.what());
    }
  }
  for (LoadedModel& m : registry_.take_startup_models()) add_model(m);
  // ElementLayout events straight from the background thread onto the bus (they need no
  // agreement with the tracked objects of a subscriber's initial state).
  worker_->set_layout_listener([this](std::vector<Event> events) { bus_.publish(std::move(events)); });
}

void Runtime::add_model(LoadedModel& m) {
  worker_->add_model(m.info.id, m.model->mesh());
  db_.add(std::move(*m.model));
  db_model_ids_.push_back(m.info.id);
  touch_.set_regions(m.info.id, m.info.regions);
}

Runtime::~Runtime() { stop(); }

void Runtime::start() {
  if (capture_.joinable()) return;
  stop_ = false;
  capture_ = std::thread([this] { capture_loop(); });
  frame_ = std::thread([this] { frame_loop(); });
  worker_->start();
}

void Runtime::stop() {
  stop_ = true;
  slot_->cv.notify_all();
  if (capture_.joinable()) capture_.join();
  if (frame_.joinable()) frame_.join();
  worker_->stop();
  bus_.close_all("the server is shutting down");
}

void Runtime::set_viewers(std::vector<layout::Viewer> viewers) {
  scene_->set_viewers(viewers);
  registry_.set_viewers(viewers);
}

ModelInfo Runtime::register_model(const ModelRequest& request) {
  LoadedModel lm = registry_.add(request);
  const ModelInfo info = lm.info;
  std::lock_guard lock(pending_mutex_);
  // Its regions as the registry holds them now: a set_model_regions between add() and this lock
  // may have replaced them already.
  for (const ModelInfo& m : registry_.list())
    if (m.id == info.id) lm.info.regions = m.regions;
  pending_.push_back(std::move(lm));
  return info;
}

ModelInfo Runtime::set_model_regions(const std::string& name, const ModelRequest& regions) {
  std::lock_guard lock(pending_mutex_);  // held over the registry's change: updates reach the frame thread in order
  const ModelInfo info = registry_.set_regions(name, regions);
  pending_regions_.emplace_back(info.id, info.regions);
  return info;
}

void Runtime::restart_source() {
  std::unique_lock lock(slot_->mutex);
  const std::uint64_t target = slot_->restarts_done + 1;
  slot_->restart_requested = true;
  slot_->cv.notify_all();
  if (!slot_->cv.wait_for(lock, std::chrono::seconds(5), [&] { return slot_->restarts_done >= target || stop_; }))
    throw RequestError(RequestError::Code::internal, "the source did not restart within 5 s");
  if (!slot_->restart_error.empty()) throw RequestError(RequestError::Code::failed_precondition, slot_->restart_error);
}

void Runtime::capture_loop() {
  if (sim_) (void)set_this_thread_nice(cfg_.sim_capture_nice);  // best effort (it can only fail for a value outside 0..19)
  sensor::SensorFrame f;
  Clock::time_point last_retry = Clock::now();
  while (!stop_) {
    bool restart = false;
    {
      std::lock_guard lock(slot_->mutex);
      std::swap(restart, slot_->restart_requested);
    }
    if (restart) {
      std::string error;
      try {
        source_->restart();
      } catch (const std::exception& e) {
        error = e.what();
      }
      std::lock_guard lock(slot_->mutex);
      slot_->restart_error = error;
      ++slot_->restarts_done;
      slot_->cv.notify_all();
    }
    const sensor::SourceStatus st = source_->status();
    if (st.state == sensor::SourceState::failed && Clock::now() - last_retry > std::chrono::duration<double>(cfg_.retry_failed_s)) {
      last_retry = Clock::now();
      try {
        source_->restart();
      } catch (const std::exception&) {
        // Still failed; status() says why.
      }
      continue;
    }
    if (st.state != sensor::SourceState::running) {
      std::unique_lock lock(slot_->mutex);
      slot_->cv.wait_for(lock, std::chrono::milliseconds(50), [&] { return slot_->restart_requested || stop_.load(); });
      continue;
    }
    if (cfg_.lockstep) {
      std::unique_lock lock(slot_->mutex);
      slot_->cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return !slot_->full || slot_->restart_requested || stop_.load(); });
      if (slot_->full) continue;  // a restart or stop first, or still busy: look again
    }
    bool got = false;
    try {
      got = source_->next(f);
    } catch (const InputError&) {
      continue;  // one bad frame: the source keeps it in status().last_error and goes on
    }
    if (!got) continue;
    const auto arrival = Clock::now();
    const std::int64_t arrival_ns = unix_now_ns();
    bool skipped = false;
    {
      std::lock_guard lock(slot_->mutex);
      skipped = slot_->full;  // the frame thread is still busy with an older one: replace it
      std::swap(slot_->frame, f);
      slot_->full = true;
      slot_->arrival = arrival;
      slot_->arrival_unix_ns = arrival_ns;
    }
    slot_->cv.notify_all();
    std::lock_guard lock(status_mutex_);
    last_frame_at_ = arrival;
    status_.frames_skipped += skipped;
  }
}

void Runtime::frame_loop() {
  sensor::SensorFrame f;
  while (!stop_) {
    {
      std::vector<LoadedModel> pending;
      std::vector<std::pair<int, touch::RegionSet>> regions;
      {
        std::lock_guard lock(pending_mutex_);
        pending.swap(pending_);
        regions.swap(pending_regions_);
      }
      for (LoadedModel& m : pending) add_model(m);
      for (auto& [id, set] : regions) touch_.set_regions(id, std::move(set));
    }
    std::int64_t arrival_ns = 0;
    Clock::time_point arrival;
    {
      std::unique_lock lock(slot_->mutex);
      slot_->cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return slot_->full || stop_.load(); });
      if (!slot_->full) continue;
      std::swap(f, slot_->frame);
      slot_->full = false;
      arrival_ns = slot_->arrival_unix_ns;
      arrival = slot_->arrival;
    }
    if (cfg_.lockstep) slot_->cv.notify_all();  // the capture thread may get the next frame
    process(f, arrival_ns, arrival);
  }
}

ObjectInfo Runtime::object_info(const perception::TrackedObject& o) const {
  ObjectInfo i;
  i.object_id = o.id;
  i.model_id = o.model >= 0 && o.model < static_cast<int>(db_model_ids_.size()) ? db_model_ids_[static_cast<size_t>(o.model)] : 0;
  i.model_name = o.model_name;
  i.T_table_object = o.T_table_object;
  i.confidence = o.confidence;
  i.moving = o.moving;
  i.ambiguous = o.ambiguous;
  i.held = o.held;
  return i;
}

void Runtime::process(sensor::SensorFrame& f, std::int64_t arrival_ns, Clock::time_point arrival) {
  (void)arrival;
  prepare_pipeline(f);
  Stamp stamp{frames_processed_, pipeline_time(f), arrival_ns, 0};
  const perception::FrameResult r = perception_->process(f.depth, stamp.time_s);
  if (!locate_table(f)) return;
  TouchFrame touches = touch_.process(r, db_, db_model_ids_, stamp.time_s);
  // The pipeline is done with the frame: from here on is the events step (above the pipeline).
  const auto events_start = Clock::now();
  stamp.ready_unix_ns = unix_now_ns();
  scene_->annotate_touches(touches.touches);
  std::map<int, ObjectInfo> now_tracked;
  std::vector<Event> events = object_events(r, stamp, now_tracked);
  annotate_motion(now_tracked, stamp.time_s);
  append_touch_events(touches, stamp, events);
  ++frames_processed_;
  const bool offer = worker_->wants_frame();
  std::vector<ObjectInfo> tracked_now;
  if (offer)
    for (const auto& [id, info] : now_tracked) tracked_now.push_back(info);
  publish_frame(std::move(events), r, touches, std::move(now_tracked), events_start);
  {
    // Called under its lock: once set_frame_observer() returns, the previous observer is not running.
    std::lock_guard lock(observer_mutex_);
    if (observer_) (*observer_)(f, *T_table_camera_, stamp.frame, stamp.time_s);
  }
  // The background thread's frame: after the events are out, and only when it wants one (then
  // the frame's images move to it, no copy).
  if (offer) {
    std::vector<Eigen::Vector3f> body_points;
    for (const perception::Cluster& b : r.bodies)
      for (size_t i = 0; i < b.points_table.size(); i += 4) body_points.push_back(b.points_table[i]);
    // The table model's heights are above the pose in use (*T_table_camera_, perception's).
    const std::span<const float> table_height = r.table.ok ? perception_->table_model().heights() : std::span<const float>();
    worker_->offer(f, *T_table_camera_, stamp.frame, stamp.time_s, std::move(tracked_now), std::move(body_points), table_height);
  }
}

// Where the table is: the pipeline's table model keeps it up to date (learned from the first
// frames, followed as it drifts, the pose refined onto it; perception/table_model.hpp), starting
// from the source's pose when the source knows one. Until a table is found the frame goes no
// further and the status says why (the server keeps running).
bool Runtime::locate_table(const sensor::SensorFrame& f) {
  const std::optional<Pose>& T = perception_->T_table_camera();
  if (!T) {
    std::lock_guard lock(status_mutex_);
    status_.table_known = false;
    status_.table_error = perception_->table_model().status().message;
    if (status_.table_error.empty()) status_.table_error = "no table found in the frames yet";
    status_.table_model = perception_->table_model().status();
    return false;
  }
  if (!T_table_camera_ || T_table_camera_->matrix() != T->matrix()) {
    T_table_camera_ = *T;
    touch_.set_camera(f.camera, *T_table_camera_);
    std::lock_guard lock(status_mutex_);
    status_.table_pose_frame = frames_processed_;
  }
  return true;
}

namespace {
// The table model's camera against the frames': sizes equal, intrinsics within TableModel::load's
// 0.1 % (a calibration file's camera, written in decimal, against the source's own).
bool same_camera(const CameraModel& a, const CameraModel& b) {
  const auto near = [](double x, double y) { return std::abs(x - y) <= 1e-3 * std::max(1.0, std::abs(y)); };
  return a.width == b.width && a.height == b.height && near(a.fx, b.fx) && near(a.fy, b.fy) && near(a.cx, b.cx) && near(a.cy, b.cy);
}
}  // namespace

// A projector calibration made for another camera than the frames' is reported (once per camera)
// in the status and on stderr; the frames are still served.
void Runtime::check_calibrated_camera(const CameraModel& frames) {
  if (!cfg_.calibrated_camera) return;
  const std::string diff = camera_difference(*cfg_.calibrated_camera, frames);
  std::string error = diff.empty() ? std::string() : cfg_.calibration_name + " is for " + diff +
                                                         ": the projector's pose is another set-up's (calibrate this camera: flowput calibrate)";
  if (!error.empty()) std::fprintf(stderr, "flowput serve: %s\n", error.c_str());
  const std::lock_guard<std::mutex> lock(status_mutex_);
  status_.calibration_error = std::move(error);
}

// Perception for this frame's camera: made once, again when it changes; with the source's table
// pose when it has one, else the table is found in the frames.
void Runtime::prepare_pipeline(const sensor::SensorFrame& f) {
  if (!perception_ || perception_camera_.width != f.camera.width || perception_camera_.height != f.camera.height ||
      perception_camera_.fx != f.camera.fx || perception_camera_.fy != f.camera.fy) {
    perception_ = f.T_table_camera ? std::make_unique<perception::Perception>(db_, f.camera, *f.T_table_camera, cfg_.pipeline)
                                   : std::make_unique<perception::Perception>(db_, f.camera, cfg_.pipeline);
    perception_camera_ = f.camera;
    if (cfg_.table_model && same_camera(cfg_.table_model->camera(), f.camera)) perception_->table_model() = *cfg_.table_model;
    check_calibrated_camera(f.camera);
    T_table_camera_.reset();  // the touch stage's camera is set again with the new pipeline's table
  }
}

// Each tracked object's velocity and yaw rate, fitted over its last poses, for the projector
// output's latency prediction (the tracker's own velocity is not in perception's result).
void Runtime::annotate_motion(std::map<int, ObjectInfo>& now_tracked, double time_s) {
  std::erase_if(motion_, [&](const auto& kv) { return !now_tracked.count(kv.first); });
  for (auto& [id, info] : now_tracked) {
    render::MotionEstimator& me = motion_[id];
    me.add(info.T_table_object, time_s);
    const render::Motion m = me.motion();
    info.velocity = m.velocity;
    info.yaw_rate = m.yaw_rate;
  }
}

// Pipeline time increases across restarts of the source (the trackers predict with it).
double Runtime::pipeline_time(const sensor::SensorFrame& f) {
  const double frame_period = 1.0 / std::max(1.0, source_->frame_rate_hz());
  if (last_time_ >= 0 && f.index <= last_source_index_) time_offset_ = last_time_ + frame_period - f.timestamp_s;
  last_source_index_ = f.index;
  double t = time_offset_ + f.timestamp_s;
  if (t <= last_time_) t = last_time_ + 1e-3;
  last_time_ = t;
  return t;
}

// What changed about the tracked objects: recognised, moved beyond the thresholds, lost.
std::vector<Event> Runtime::object_events(const perception::FrameResult& r, const Stamp& stamp, std::map<int, ObjectInfo>& now_tracked) {
  std::vector<Event> events;
  auto event = [&](EventKind kind, const ObjectInfo& o) {
    Event e;
    e.frame = stamp.frame;
    e.time_s = stamp.time_s;
    e.frame_arrival_unix_ns = stamp.arrival_unix_ns;
    e.ready_unix_ns = stamp.ready_unix_ns;
    e.kind = kind;
    e.object = o;
    if (kind == EventKind::object_lost) e.reason = "tracking lost it (its alignment was rejected " + std::to_string(cfg_.pipeline.tracker.frames_to_lose) + " frames in a row)";
    events.push_back(std::move(e));
  };
  for (const perception::TrackedObject& o : r.objects) {
    const ObjectInfo info = object_info(o);
    const auto last = last_sent_.find(o.id);
    if (o.status == perception::TrackStatus::lost) {
      event(EventKind::object_lost, info);
      last_sent_.erase(o.id);
      continue;
    }
    now_tracked[o.id] = info;
    if (o.status == perception::TrackStatus::recognised || last == last_sent_.end()) {
      event(EventKind::object_recognised, info);
      last_sent_[o.id] = info;
    } else if (translation_distance(last->second.T_table_object, info.T_table_object) > cfg_.move_threshold ||
               rotation_distance(last->second.T_table_object, info.T_table_object) > cfg_.move_threshold_angle ||
               last->second.moving != info.moving || last->second.held != info.held) {
      event(EventKind::object_moved, info);
      last->second = info;
    }
  }
  // Tracks perception no longer reports without a lost state (none today) keep their last state.
  for (const auto& [id, info] : last_sent_)
    if (!now_tracked.count(id)) now_tracked[id] = info;
  return events;
}

// Every touch event of the frame (down, move, up), after the object events of the same frame.
void Runtime::append_touch_events(const TouchFrame& touches, const Stamp& stamp, std::vector<Event>& events) {
  for (const TouchInfo& t : touches.touches) {
    Event e;
    e.frame = stamp.frame;
    e.time_s = stamp.time_s;
    e.frame_arrival_unix_ns = stamp.arrival_unix_ns;
    e.ready_unix_ns = stamp.ready_unix_ns;
    e.kind = EventKind::touch;
    e.touch = t;
    events.push_back(std::move(e));
  }
}

void Runtime::publish_frame(std::vector<Event> events, const perception::FrameResult& r, const TouchFrame& touches,
                            std::map<int, ObjectInfo> now_tracked, Clock::time_point events_start) {
  std::lock_guard lock(status_mutex_);
  // Published under the status lock, so a subscriber's initial state and the events after it
  // fit together (subscribe() takes the same lock).
  bus_.publish(std::move(events));
  const auto done = Clock::now();
  Timings tm;
  tm.preprocess_ms = r.timings.preprocess_ms;
  tm.tracking_ms = r.timings.tracking_ms;
  tm.recognition_ms = r.timings.recognition_ms;
  tm.total_ms = r.timings.total_ms;
  tm.touch_ms = touches.touch_ms;
  tm.events_ms = std::chrono::duration<double, std::milli>(done - events_start).count();
  status_.last = tm;
  recent_.push_back(tm);
  if (recent_.size() > 100) recent_.pop_front();
  processed_at_.push_back(done);
  while (!processed_at_.empty() && done - processed_at_.front() > std::chrono::seconds(1)) processed_at_.pop_front();
  status_.frames_processed = frames_processed_;
  status_.table_known = true;
  status_.table_error = r.table.ok ? std::string() : r.table.message;  // a table pose, but its model is not usable (the plane alone)
  status_.table_model = r.table;
  tracked_ = std::move(now_tracked);
  touch_points_.clear();
  for (const TouchInfo& t : touches.touches)
    if (t.phase != TouchPhase::up) touch_points_.push_back(t.point_table);
  status_cv_.notify_all();
}

std::shared_ptr<Subscription> Runtime::subscribe(bool initial_state) {
  std::lock_guard lock(status_mutex_);
  std::vector<Event> initial;
  if (initial_state)
    for (const auto& [id, o] : tracked_) {
      Event e;
      e.kind = EventKind::object_recognised;
      e.object = o;
      e.frame = status_.frames_processed;
      e.publish_unix_ns = unix_now_ns();
      initial.push_back(e);
    }
  return bus_.subscribe(initial);
}

std::vector<ObjectInfo> Runtime::tracked_objects() const {
  std::lock_guard lock(status_mutex_);
  std::vector<ObjectInfo> out;
  for (const auto& [id, o] : tracked_) out.push_back(o);
  return out;
}

namespace {
double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}
}  // namespace

RuntimeStatus Runtime::status() const {
  RuntimeStatus s;
  {
    std::lock_guard lock(status_mutex_);
    s = status_;
    for (const auto& [id, o] : tracked_) s.objects.push_back(o);
    const auto now = Clock::now();
    s.frame_rate_hz = static_cast<double>(
        std::count_if(processed_at_.begin(), processed_at_.end(), [&](const Clock::time_point& t) { return now - t <= std::chrono::seconds(1); }));
    std::vector<double> a, b, c, d, e, g;
    for (const Timings& t : recent_) {
      a.push_back(t.preprocess_ms), b.push_back(t.tracking_ms), c.push_back(t.recognition_ms), d.push_back(t.total_ms), e.push_back(t.events_ms);
      g.push_back(t.touch_ms);
    }
    s.median = {median_of(a), median_of(b), median_of(c), median_of(d), median_of(e), median_of(g)};
    if (last_frame_at_) s.source.seconds_since_last_frame = std::chrono::duration<double>(Clock::now() - *last_frame_at_).count();
  }
  s.source.description = source_->describe();
  s.source.status = source_->status();
  s.source.nominal_frame_rate_hz = source_->frame_rate_hz();
  s.source.stalled = s.source.status.state == sensor::SourceState::running && s.source.seconds_since_last_frame > cfg_.stall_after_s;
  s.subscribers = bus_.subscribers();
  s.subscribers_dropped = bus_.dropped();
  s.events_published = bus_.published();
  s.models = registry_.list().size();
  s.background = scene_->background();
  return s;
}

void Runtime::set_frame_observer(FrameObserver observer) {
  std::lock_guard lock(observer_mutex_);
  observer_ = observer ? std::make_shared<const FrameObserver>(std::move(observer)) : nullptr;
}

bool Runtime::wait_for_frames(std::int64_t n, double timeout_s) const {
  std::unique_lock lock(status_mutex_);
  return status_cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return status_.frames_processed >= n; });
}

}  // namespace flowput::server
