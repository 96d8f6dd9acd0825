#pragma once
// The closed loop on the simulated table (issue 7, "The closed loop"), one frame at a time:
//
//   sim frame (lit by the previous frame's projector image) → perception → touch (+ regions)
//   → app → surface (table map, ProjectabilityCache, maximum-space layer) → layout → render
//   (through the projector model, latency-predicted) → the simulator's projector light
//   → optionally the view of a user seated at the south edge.
//
// Everything is deterministic for a scenario, a seed and a config (the layout's time budget is
// set so high that it is never what stops it). The loop also scripts the user: app actions at
// given times ("pin peak"), hands that carry an object only while it moves, and touches on the
// app's own elements (a hand reaching to wherever the layout put a palette's swatch) through the
// simulator's run-time hand overrides.
//
// Not thread-safe; owns a GL context (render::Renderer): use it from one thread.
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "apps/app.hpp"
#include "io/bop_scene.hpp"
#include "layout/held_heights.hpp"
#include "layout/layout.hpp"
#include "layout/sight.hpp"
#include "perception/pipeline.hpp"
#include "render/prediction.hpp"
#include "render/renderer.hpp"
#include "sim/simulator.hpp"
#include "surface/body_cover.hpp"
#include "surface/max_space.hpp"
#include "surface/projectability_cache.hpp"
#include "surface/table_map.hpp"
#include "touch/touch_regions.hpp"

namespace flowput::apps {

// A scripted app action (App::act) at a time.
struct ScriptedAction {
  double time_s = 0;
  std::string action;
};

// A scripted touch on an element the app shows: hand `hand` (a scenario hand without touches of
// its own) reaches in and presses the element's point `local` (0..1 across, 0..1 down) wherever
// the layout shows it at that moment.
struct ElementTouch {
  double time_s = 0;         // moment of contact
  std::string element;       // AppElement::id
  Eigen::Vector2f local = Eigen::Vector2f(0.5f, 0.5f);
  std::string hand;          // scenario hand name
  double dwell_s = 0.5;
};

struct DemoConfig {
  int frames = 0;                   // 0: the scenario's
  float cell = 0.004f;              // metres: the table map's cells (surface, layout)
  int view_width = 640, view_height = 400;  // the seated user's view, pixels (0: none)
  float view_fov_deg = 38;          // degrees: its horizontal field of view
  Eigen::Vector3f view_target = Eigen::Vector3f(0, 0.03f, 0);  // table frame, metres: where the user looks
  int view_threads = 2;             // the view is rendered in this many horizontal bands at once
  float obstacle_height = 0.01f;    // metres: table-map cells higher than this are obstacles for the layout
  int obstacle_grow = 1;            // cells the obstacles are grown by
  float element_gap = 0.012f;       // metres kept between elements and obstacles (beyond obstacle_grow)
  bool carry_only_while_moving = true;  // hands that carry an object are away while it stands still
  double carry_margin_s = 0.25;     // seconds the carrying hand arrives before the move and stays after it
  float body_margin = 0.02f;        // metres: the cells under and behind (from the camera) a hand or arm, grown by this, keep their P (as the server's)
  double hold_touched_s = 0.5;      // seconds: an element touched this recently stays where it is (as the server's)
  std::vector<ScriptedAction> actions;
  std::vector<ElementTouch> element_touches;
  std::map<std::string, touch::RegionSet> regions;  // touch regions by model name
  render::RendererConfig renderer;
  // The people at the table the layout places elements for (each element for the one nearest its
  // anchor: seen by them, facing them, clear of their arm). Empty: one per table side the
  // scenario's touching hands come from (the south first; the south seat alone when none touch),
  // right-handed, eyes 0.45 m beyond the middle of that edge and 0.45 m up (the south one is the
  // user's view).
  std::vector<layout::Viewer> viewers;
  layout::SightConfig sight;        // the viewers' and the projector's lines of sight over the table map
  layout::LayoutConfig layout = [] {
    layout::LayoutConfig c;
    c.time_budget_ms = 2000;        // never the limit: the loop stays deterministic
    return c;
  }();
  surface::ProjectabilityCacheConfig cache;
  surface::MaxSpaceConfig max_space = [] {
    surface::MaxSpaceConfig c;
    c.downsample = 1;               // the grid is already coarse (4 mm)
    c.close_iterations = 1;
    c.max_reach = 0.12f;            // metres: the context map around the relief, not the whole table
    return c;
  }();
};

// Something that happened, for the events summary.
struct DemoEvent {
  int frame = 0;
  double time_s = 0;
  std::string kind;    // recognised, touch, photo shown, pinned, move started, move ended, ...
  std::string detail;
};

// One frame's results (kept until the next step()).
struct DemoFrame {
  int index = 0;
  double time_s = 0;
  sim::SceneState truth;                   // what the simulator knows (with the loop's overrides)
  BopFrame sensor;                         // depth, colour (lit by the projector), IR, instances
  perception::FrameResult perception;
  std::vector<touch::TouchEvent> touches;  // with regions
  AppOutput app;
  surface::TableGrid grid;
  cv::Mat1b P;                             // projectability used by the layout (0 good .. 255 bad)
  cv::Mat1b obstacles;                     // layout obstacles (raised things, grown)
  cv::Mat1b projected;                     // cells the previous projector frame lit
  std::vector<std::vector<Eigen::Vector2f>> context_clips;  // table metres, per context layer
  cv::Mat1b unlit;                         // cells in the projector's shadow (obstacles, P = 255)
  std::vector<cv::Mat1b> hidden;           // per viewer: the table hidden from their eye
  std::vector<layout::Element> elements;   // as given to the layout
  layout::LayoutResult layout;
  std::vector<ShownElement> shown;         // visible elements where they were drawn
  render::RenderScene scene;
  ColorImage projector;                    // the frame the projector shows from now on
  ColorImage user_view;                    // lit by it, at time_s + latency (empty without a view)
  std::vector<DemoEvent> events;           // new in this frame
};

// Why no DemoLoop can render here — the renderer's reason (no headless EGL, no GL) — or "" when
// one can. A test may skip for this reason and no other.
std::string renderer_unavailable();

class DemoLoop {
 public:
  // Throws InputError when the scenario's projector is disabled or the renderer cannot be made
  // (the reason from render::Renderer::create), or a scripted hand is not in the scenario.
  DemoLoop(const sim::Scenario& scenario, App& app, DemoConfig cfg = {});
  ~DemoLoop();

  int num_frames() const;
  int next_frame() const { return next_; }
  bool done() const { return next_ >= num_frames(); }
  const DemoFrame& step();                 // runs the next frame
  const DemoFrame& last() const { return frame_; }

  const sim::Simulator& simulator() const { return sim_; }
  const render::Renderer& renderer() const { return *renderer_; }
  const std::vector<DemoEvent>& events() const { return events_; }
  const DemoConfig& config() const { return cfg_; }
  // The user's eyes: 0.45 m south of the table's edge, 0.45 m above it, looking at the centre.
  const CameraModel& eye() const { return eye_; }
  const Pose& T_table_eye() const { return T_table_eye_; }
  const std::vector<layout::Viewer>& viewers() const { return viewers_; }

 private:
  sim::SceneOverrides overrides(double t) const;
  void log(double t, const std::string& kind, const std::string& detail);

  sim::Simulator sim_;
  App& app_;
  DemoConfig cfg_;
  perception::ModelDatabase db_;
  std::map<std::string, const TriangleMesh*> meshes_;  // by model name
  std::unique_ptr<perception::Perception> perception_;
  std::unique_ptr<touch::TouchTracker> tracker_;
  std::unique_ptr<render::Renderer> renderer_;
  surface::TableGrid grid_;
  std::unique_ptr<surface::TableMapper> mapper_;
  surface::TableMap table_;
  surface::ProjectabilityCache cache_;
  cv::Mat1b coverage_;                     // cells the projector can light
  std::map<int, surface::MaxSpace> max_space_;         // per track id
  std::map<int, render::MotionEstimator> motion_;      // per track id
  std::map<int, int> moving_frames_, still_frames_;    // per track id: debouncing the move events
  std::map<int, bool> moving_;
  std::map<int, std::vector<Eigen::Vector2f>> uv_cache_;  // per model index
  layout::Layout layout_;
  std::vector<layout::Viewer> viewers_;
  std::vector<layout::HiddenMask> sight_;  // per viewer, kept across frames
  layout::HiddenMask projector_sight_;
  layout::HeldHeights held_heights_;       // the heights the lines of sight are drawn over
  cv::Mat1f height_sigma_;                 // the depth noise σ per cell (layout::range_sigma)
  CameraModel eye_;
  Pose T_table_eye_;
  ColorImage projector_image_;
  std::vector<ShownElement> shown_;
  surface::BodyHeldP body_P_;                 // P under the hands and arms, held from before them
  std::map<std::string, double> touched_at_;  // per element id: when a touch was last on it (seconds)
  std::vector<DemoEvent> events_;
  std::map<std::string, size_t> hand_index_;
  std::vector<std::pair<double, double>> carry_windows_;  // per hand: present in [a, b] (carrying hands)
  int next_ = 0;
  DemoFrame frame_;
};

}  // namespace flowput::apps
