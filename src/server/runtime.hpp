#pragma once
// The running system (issue 6, §8.1): a capture thread takes frames from the source and keeps only
// the latest; a frame thread runs perception and then touch detection on it as soon as it is free
// and publishes what happened (objects recognised, moved, lost; touches down, move, up) on the
// event bus. Nothing on this path waits for a
// client: a slow client only overflows its own queue (EventBus).
//
// The source failing (a recording ends, a device is unplugged, frames stop) is reported in
// status(); the tracked objects are kept; the frame thread resumes when frames come back (a
// failed source is retried every retry_failed_s; an ended one plays again on restart_source()).
// Pipeline time keeps increasing across source restarts.
//
// No gRPC here: grpc_server.hpp serves a Runtime. Thread safety: every public method may be
// called from any thread.
#include <atomic>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "perception/pipeline.hpp"
#include "render/prediction.hpp"
#include "sensor/frame_source.hpp"
#include "render/scene.hpp"
#include "server/event_bus.hpp"
#include "server/layout_worker.hpp"
#include "server/model_registry.hpp"
#include "server/scene_state.hpp"
#include "server/touch_stage.hpp"
#include "server/tuio_config.hpp"

namespace flowput::sensor {
class SimSource;
}

namespace flowput::server {

struct ServerConfig {
  EventBusConfig events;
  ModelLimits models;
  perception::PipelineConfig pipeline;
  TouchStageConfig touch;               // contacts and the touch tracker (touch_stage.hpp)
  float move_threshold = 0.002f;        // metres an object must move since its last event for an ObjectMoved
  float move_threshold_angle = 0.0175f; // radians (1°) of rotation, likewise
  double stall_after_s = 1.0;           // seconds without a frame from a running source: reported as stalled
  double retry_failed_s = 2.0;          // seconds between attempts to reopen a failed source
  LayoutWorkerConfig background;        // the background thread: table map, projectability, layout
  // Niceness (0..19) of the capture thread when the source is the simulator: it renders every
  // frame there (as much CPU as perception), work a camera does in its own hardware, so it yields
  // the cores to the frame thread and event delivery (thread_priority.hpp). 0: as the others.
  int sim_capture_nice = 10;
  // The capture thread waits until the frame thread has taken a frame before it gets the next:
  // no frame is ever skipped, so a source that is not paced in real time (sim with real_time
  // off, `serve --fast`) gives the same frames whatever the machine's load (tests). Off for a
  // live source: a waiting camera frame is replaced by a newer one.
  bool lockstep = false;
  SceneLimits scene;                    // elements, images, content
  // The people at the table (layout/sight.hpp), the first the default viewer of every element;
  // empty: the south seat. The config file's `viewers` key; the API's Surface/SetViewers replaces them.
  std::vector<layout::Viewer> viewers;
  // TUIO output (tuio_output.hpp) when set: the config file's `tuio` key; `serve --tuio` sets or
  // overrides it. The Runtime itself does not use it (the serve command starts the output).
  std::optional<TuioConfig> tuio;
  // A learned table model (`serve --table-model`, from the calibration's empty-table capture):
  // perception starts with it instead of learning the table from its first frames, when the
  // frames' camera is the one it was made for (size and intrinsics); otherwise it is not used.
  std::shared_ptr<const perception::TableModel> table_model;
  // The camera the projector calibration (`serve --calibration F`, named here for messages) was
  // made for. Frames of another camera (core/camera_check.hpp) are still processed, but the
  // projector's pose is that of another set-up: RuntimeStatus::calibration_error says so.
  std::optional<CameraModel> calibrated_camera;
  std::string calibration_name;
};

struct Timings {
  // total_ms: perception's whole frame; touch_ms: touch detection, tracking and regions after it.
  double preprocess_ms = 0, tracking_ms = 0, recognition_ms = 0, total_ms = 0, events_ms = 0, touch_ms = 0;
};

struct SourceReport {
  std::string description;
  sensor::SourceStatus status;
  bool stalled = false;                 // running, but no frame for stall_after_s
  double nominal_frame_rate_hz = 0;
  double seconds_since_last_frame = -1; // -1: none yet
};

struct RuntimeStatus {
  SourceReport source;
  double frame_rate_hz = 0;             // processed frames per second over the last second
  std::int64_t frames_processed = 0, frames_skipped = 0;
  Timings last, median;                 // median of the last 100 frames
  std::vector<ObjectInfo> objects;      // tracked now
  size_t subscribers = 0;
  std::uint64_t subscribers_dropped = 0, events_published = 0;
  size_t models = 0;
  bool table_known = false;
  std::string table_error;              // why the table is not known yet
  std::string calibration_error;        // the frames are not from the calibrated camera (both named)
  perception::TableStatus table_model;  // the per-pixel table model after the last frame
  std::int64_t table_pose_frame = -1;   // the frame that last set or moved the table pose (a plane refit), -1: none
  BackgroundReport background;          // the layout thread's state and timings
};

class Runtime {
 public:
  // Reads the state file's models (InputError when broken). Threads start in start().
  Runtime(std::unique_ptr<sensor::FrameSource> source, ServerConfig cfg = {}, std::filesystem::path state_file = {});
  ~Runtime();
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  void start();
  // Stops the threads and closes every subscription (idempotent).
  void stop();

  // Throws RequestError; see ModelRegistry::add. The model takes part from the next frame on.
  ModelInfo register_model(const ModelRequest& request);
  // Throws RequestError; see ModelRegistry::set_regions. Touches are named by the new regions from
  // the next frame on; a refused request leaves the old ones in use.
  ModelInfo set_model_regions(const std::string& name, const ModelRequest& regions);
  std::vector<ModelInfo> models() const { return registry_.list(); }

  RuntimeStatus status() const;
  std::vector<ObjectInfo> tracked_objects() const;
  // A subscription with, when initial_state, the tracked objects first as object_recognised
  // events (sequence 0).
  std::shared_ptr<Subscription> subscribe(bool initial_state);
  void unsubscribe(const std::shared_ptr<Subscription>& s) { bus_.unsubscribe(s); }
  EventBus& bus() { return bus_; }

  // Asks the capture thread to restart the source; returns once it has tried (or after 5 s).
  // Throws RequestError(failed_precondition) with the source's reason when the restart failed.
  void restart_source();
  // The simulator when the source is one, else nullptr (for the Simulation service).
  sensor::SimSource* sim_source() const { return sim_; }
  const ServerConfig& config() const { return cfg_; }

  // The viewers (SceneState::set_viewers: RequestError(invalid_argument) for bad ones, nothing changed), kept in the
  // state file (RequestError(internal) when it cannot be written; the scene has them then). A
  // restart starts with the state file's viewers, else the config's.
  void set_viewers(std::vector<layout::Viewer> viewers);

  // Elements, object content and surface settings, and what the background thread made of them.
  SceneState& scene() { return *scene_; }
  const SceneState& scene() const { return *scene_; }
  LayoutWorker& background() { return *worker_; }
  // What the projector should show now: the latest state as a render scene (scene_render.hpp).
  render::RenderScene render_scene() const;

  // Called on the frame thread with every processed frame, after its events are published and
  // before the background thread takes its images (the web inspector's live images). It must be
  // quick: copy what it needs, when it needs it, and return (it runs under the lock that
  // set_frame_observer takes, so once that returns the previous observer is not running and will
  // not be called again). Empty: none. Any thread may set it, but not the observer itself.
  using FrameObserver = std::function<void(const sensor::SensorFrame& frame, const Pose& T_table_camera, std::int64_t frame_count, double time_s)>;
  void set_frame_observer(FrameObserver observer);

  // Blocks until `n` frames have been processed in total or the timeout passes; returns whether
  // they were (tests, bench).
  bool wait_for_frames(std::int64_t n, double timeout_s) const;

 private:
  struct Slot;
  void capture_loop();
  void frame_loop();
  // One frame, as the sequence of its stages (DESIGN.md "One frame").
  void process(sensor::SensorFrame& frame, std::int64_t arrival_unix_ns, std::chrono::steady_clock::time_point arrival);
  // The stages of process().
  bool locate_table(const sensor::SensorFrame& f);
  void prepare_pipeline(const sensor::SensorFrame& f);
  void check_calibrated_camera(const CameraModel& frames);
  double pipeline_time(const sensor::SensorFrame& f);
  struct Stamp {
    std::int64_t frame = 0;
    double time_s = 0;
    std::int64_t arrival_unix_ns = 0;
    std::int64_t ready_unix_ns = 0;  // perception and touch done (Event::ready_unix_ns)
  };
  std::vector<Event> object_events(const perception::FrameResult& r, const Stamp& stamp, std::map<int, ObjectInfo>& now_tracked);
  static void append_touch_events(const TouchFrame& touches, const Stamp& stamp, std::vector<Event>& events);
  void publish_frame(std::vector<Event> events, const perception::FrameResult& r, const TouchFrame& touches,
                     std::map<int, ObjectInfo> now_tracked, std::chrono::steady_clock::time_point events_start);
  void add_model(LoadedModel& m);
  ObjectInfo object_info(const perception::TrackedObject& o) const;
  void annotate_motion(std::map<int, ObjectInfo>& now_tracked, double time_s);

  ServerConfig cfg_;
  std::unique_ptr<sensor::FrameSource> source_;
  sensor::SimSource* sim_ = nullptr;
  std::string state_file_name_;  // for messages
  ModelRegistry registry_;
  EventBus bus_;
  std::unique_ptr<SceneState> scene_;
  std::unique_ptr<LayoutWorker> worker_;

  // Perception and what feeds it: only the frame thread touches these.
  perception::ModelDatabase db_;
  std::vector<int> db_model_ids_;          // database index → model id
  std::unique_ptr<perception::Perception> perception_;
  TouchStage touch_;
  std::optional<Pose> T_table_camera_;
  CameraModel perception_camera_;
  std::int64_t frames_processed_ = 0;
  double time_offset_ = 0, last_time_ = -1;
  std::int64_t last_source_index_ = -1;
  std::map<int, ObjectInfo> last_sent_;    // object id → its state in the last event
  std::map<int, render::MotionEstimator> motion_;  // object id → its fitted motion (latency prediction)

  std::mutex observer_mutex_;
  std::shared_ptr<const FrameObserver> observer_;  // under observer_mutex_, and called under it

  // Models registered and touch regions replaced while running, waiting for the frame thread
  // (which takes the models first: a model's region update can follow its registration).
  std::mutex pending_mutex_;
  std::vector<LoadedModel> pending_;
  std::vector<std::pair<int, touch::RegionSet>> pending_regions_;  // model id, its regions

  // The latest frame (capture → frame thread), and the restart handshake.
  std::unique_ptr<Slot> slot_;

  // Status, written by the threads.
  mutable std::mutex status_mutex_;
  mutable std::condition_variable status_cv_;
  RuntimeStatus status_;
  std::deque<Timings> recent_;             // the last 100
  std::deque<std::chrono::steady_clock::time_point> processed_at_;  // the last second
  std::map<int, ObjectInfo> tracked_;
  std::vector<Eigen::Vector3f> touch_points_;  // the touches down now (render_scene's dots)
  std::optional<std::chrono::steady_clock::time_point> last_frame_at_;

  std::atomic<bool> stop_{false};
  std::thread capture_, frame_;
};

}  // namespace flowput::server
