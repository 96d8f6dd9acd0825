#pragma once
// The background thread of the running system (§8.1: "not on the frame path"): keeps the table
// map, the projectability map and the element layout current from the latest frame.
//
// Hand-over: the frame thread calls offer() after it published its events, and only when
// wants_frame() (the worker finished an update and its period passed): offer() moves the frame's
// images into a snapshot (no copy) and swaps a shared_ptr under a mutex that the worker holds
// only for that swap — the frame thread never waits for an update.
//
// One update, on the latest snapshot:
//   1. table map from colour / IR / depth (surface::TableMapper; a source without colour gets a
//      uniform grey: P then comes from depth alone, and status says so);
//   2. projectability through the ProjectabilityCache: what is projected is the elements' last
//      placements and the context layers' clip masks; under them the cached colour is kept and
//      the IR decides stale cells (§5.1.5); the SceneState's weights and user mask;
//      hands and arms are transient (§4.1.3): the cells they cover or hide from the camera keep
//      the P they had before (so a hand reaching for an element does not push it away);
//   3. obstacles: the tracked objects' footprints (the model's vertices by the latest pose,
//      their convex hull on the table, grown by footprint_margin), and the table in the
//      projector's shadow behind tall objects (from the table map's heights; also P = 255 there);
//      and beyond the projector's image (also P = 255 there); what each viewer cannot see
//      (layout/sight.hpp, HiddenMask: only the shadows of columns whose height changed are
//      redrawn), for the elements laid out in their sight; all over the held height map
//      (layout/held_heights.hpp: a cell changes only beyond the depth noise's dead-band, so that
//      a still scene redraws almost nothing);
//   4. anchors on objects become table points by the latest pose (an element whose object is not
//      tracked is hidden, with the reason — unless the frame was handed over before the worker
//      first saw the element with that anchor: the frame may then predate the object's
//      recognition, so the element keeps its last placement, or stays "pending" when new, until
//      an update on a frame handed over after it);
//   5. layout::Layout with its history (hysteresis, smoothing), the viewers' arms in the cost, and
//      the hands and arms present now (an element under them for LayoutConfig::cover_hold_s
//      moves out; a passing hand moves nothing); max_distance checked after it;
//   6. the maximum-space layer of every object with a context layer (its clip contour);
//   7. placements, P, clips and timings published to the SceneState (GetLayout, GetMap, status).
//   8. ElementLayout events for the elements whose place, visibility or status changed since the
//      last one sent for them (beyond 1 mm, 0.5°, 0.5 % scale), and "removed" for removed ones,
//      through the layout listener (the Runtime puts them on the event bus).
// A change of the elements wakes the worker at once (no waiting for the next period).
//
// Thread safety: offer() from the frame thread, add_model() from any; the rest is the worker's.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <thread>
#include <vector>

#include "core/mesh.hpp"
#include "layout/held_heights.hpp"
#include "layout/layout.hpp"
#include "layout/sight.hpp"
#include "sensor/frame_source.hpp"
#include "server/event.hpp"
#include "server/scene_state.hpp"
#include "surface/body_cover.hpp"
#include "surface/max_space.hpp"
#include "surface/projectability_cache.hpp"
#include "surface/table_map.hpp"
#include "touch/touch_contacts.hpp"

namespace flowput::server {

struct LayoutWorkerConfig {
  surface::TableGrid grid = surface::TableGrid::covering(-0.8f, -0.5f, 0.8f, 0.5f, 0.004f);  // metres: the table map (4 mm cells)
  double period_s = 0.1;             // seconds: at most one update this often (unless elements change)
  surface::TableMapConfig map;
  surface::ProjectabilityCacheConfig cache;
  layout::LayoutConfig layout = [] {
    layout::LayoutConfig c;
    c.time_budget_ms = 20;           // milliseconds: off the frame path, a larger budget than the layout's default
    return c;
  }();
  surface::MaxSpaceConfig max_space;
  float footprint_margin = 0.01f;    // metres: a tracked object's footprint is grown by this to be an obstacle
  float body_margin = 0.02f;         // metres: the cells under and behind (from the camera) a hand or arm, grown by this, keep their P
  double hold_touched_s = 0.5;       // seconds: an element touched this recently stays where it is
  int max_footprint_vertices = 4000; // model vertices used for a footprint (evenly subsampled beyond)
  int nice = 10;                     // niceness of the background thread (0..19; 0 = the frame thread's): not latency-critical (thread_priority.hpp)
  layout::SightConfig sight;         // lines of sight of the viewers and the projector over the held heights
  // The lines of sight are drawn over the table map's heights held against the depth noise: a
  // cell changes beyond hold.sigmas × σ at its range from the camera, σ from depth_sigma
  // (range → σ, metres; the default the Kinect v2 model's, as the touch stage's).
  layout::HeightHoldConfig hold;
  touch::DepthSigmaTable depth_sigma;
  // The projector (its model and pose in the table frame, metres): the table in its shadow behind
  // tall objects and the table its image does not reach are not projectable. Unset: no projector
  // known (neither is computed).
  struct Projector {
    CameraModel model;
    Pose T_table_projector = Pose::Identity();
  };
  std::optional<Projector> projector;
};

// What one update's lines of sight were computed from and gave (tests: the incremental masks
// against the whole recomputation on the same heights).
struct SightSnapshot {
  const cv::Mat1f& heights;                 // the held heights (hands and arms removed first)
  const cv::Mat1b* projector_shadow;        // the projector's HiddenMask (null: no projector)
  const cv::Mat1b* outside;                 // cells beyond the projector's image (null: no projector)
  const std::vector<layout::Viewer>& viewers;
  const std::vector<layout::HiddenMask>& hidden;  // per viewer
};

// What the frame thread hands over.
struct FrameSnapshot {
  std::int64_t frame = 0;
  double time_s = 0;
  CameraModel camera;
  Pose T_table_camera = Pose::Identity();
  // Perception's per-pixel table model for T_table_camera (TableModel::heights(): the table's own
  // height above that plane per depth pixel), empty when it has none: the table map's heights are
  // above it (surface/table_map.hpp).
  std::vector<float> table_height;
  DepthImage depth;
  ColorImage color;
  IrImage ir;
  std::vector<ObjectInfo> objects;
  std::vector<Eigen::Vector3f> body_points;  // arms and hands (perception's border clusters), table frame, subsampled
  std::chrono::steady_clock::time_point offered_at;  // when offer() took it (after its objects were tracked)
};

class LayoutWorker {
 public:
  LayoutWorker(SceneState& scene, LayoutWorkerConfig cfg = {});
  ~LayoutWorker();
  LayoutWorker(const LayoutWorker&) = delete;
  LayoutWorker& operator=(const LayoutWorker&) = delete;

  void start();
  void stop();
  // The model's mesh (object frame, metres) for footprints and the renderer.
  void add_model(int model_id, const TriangleMesh& mesh);
  std::shared_ptr<const TriangleMesh> mesh(int model_id) const;

  // Frame thread: whether the worker wants a frame now (a flag).
  bool wants_frame() const { return want_.load(); }
  // Frame thread: a new frame and the objects tracked in it. Nothing when the worker does not want
  // one; otherwise the frame's images move into the snapshot (`f`'s are left empty). Never blocks
  // on an update.
  // `table_height`: perception's table model for T_table_camera (FrameSnapshot::table_height),
  // copied; empty: the plane.
  void offer(sensor::SensorFrame& f, const Pose& T_table_camera, std::int64_t frame, double time_s, std::vector<ObjectInfo> objects,
             std::vector<Eigen::Vector3f> body_points = {}, std::span<const float> table_height = {});
  // Called on the worker thread after each published layout with its ElementLayout events (when
  // there are any). Set before start().
  void set_layout_listener(std::function<void(std::vector<Event>)> listener) { listener_ = std::move(listener); }
  // Called on the worker thread after each update's lines of sight (tests). Set before start().
  void set_sight_listener(std::function<void(const SightSnapshot&)> listener) { sight_listener_ = std::move(listener); }
  // The latest snapshot's objects and time (for the renderer).
  std::shared_ptr<const FrameSnapshot> latest() const;
  const LayoutWorkerConfig& config() const { return cfg_; }
  // Blocks until `n` layout updates have been published or the timeout passes (tests).
  bool wait_for_updates(std::uint64_t n, double timeout_s) const;

 private:
  void loop();
  void update(const FrameSnapshot& s);
  void layout_events(const FrameSnapshot& s, const std::vector<Placement>& placements);
  cv::Mat1b footprints(const std::vector<ObjectInfo>& objects, std::map<int, std::vector<Eigen::Vector2f>>* hulls) const;
  // Step 3's lines of sight over `heights`: the projector's shadow and the table beyond its image
  // into `obstacles` and pm.P (255), and each viewer's hidden mask (sharing viewer_masks_' buffers).
  std::vector<cv::Mat1b> sight(const cv::Mat1f& heights, const std::vector<layout::Viewer>& viewers, cv::Mat1b& obstacles,
                               surface::ProjectabilityMap& pm);

  SceneState& scene_;
  LayoutWorkerConfig cfg_;
  mutable std::mutex mutex_;            // guards snapshot_, latest_, meshes_
  mutable std::condition_variable cv_;
  std::shared_ptr<FrameSnapshot> snapshot_;   // the newest, not yet taken
  std::shared_ptr<const FrameSnapshot> latest_;  // the one the last update used
  std::map<int, std::shared_ptr<const TriangleMesh>> meshes_;
  std::atomic<bool> want_{true}, stop_{false};
  std::thread thread_;

  // Worker-only state.
  std::unique_ptr<surface::TableMapper> mapper_;
  Pose mapper_T_ = Pose::Identity();
  surface::TableMap tmap_;
  std::unique_ptr<surface::ProjectabilityCache> cache_;
  std::uint64_t cache_surface_version_ = 0;
  surface::ProjectabilityConfig cache_cfg_;
  layout::Layout layout_;
  std::map<int, surface::MaxSpace> max_space_;
  std::vector<Placement> last_placements_;
  surface::BodyHeldP body_P_;           // P under the hands and arms held from before them
  std::vector<double> recent_total_;
  std::uint64_t updates_ = 0;
  std::uint64_t seen_elements_version_ = 0;
  ColorImage grey_;
  std::function<void(std::vector<Event>)> listener_;
  std::function<void(const SightSnapshot&)> sight_listener_;
  // Lines of sight, kept incrementally across updates (layout/sight.hpp): the projector's shadow,
  // one mask per viewer (by index into the scene's viewers), and the table beyond the
  // projector's image (fixed: the grid and the projector are the configuration's).
  layout::HiddenMask projector_mask_;
  std::vector<layout::HiddenMask> viewer_masks_;
  layout::HeldHeights held_;
  cv::Mat1f sigma_;                     // σ of the depth noise per cell (for the mapper's camera)
  std::uint64_t sight_masks_ = 0, sight_incremental_ = 0;
  cv::Mat1b outside_;
  std::map<std::string, ElementLayoutInfo> sent_;  // element id -> its last ElementLayout event
  // Element id -> the object it is anchored to and when an update first saw it so (step 4).
  std::map<std::string, std::pair<int, std::chrono::steady_clock::time_point>> anchor_seen_;
};

}  // namespace flowput::server
