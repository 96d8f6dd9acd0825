#pragma once
// The simulated table: a scenario turned into camera frames with full ground truth.
//
// World frame = table frame (z up, z = 0 the table top). The depth camera (Kinect v2-like, §7)
// looks down from about 95 cm; its IR image comes from the same sensor and does not see the
// projector's light (§5.1.5); the colour image is registered to the depth camera and sees the
// projected light. A frame is a pure function of the scenario, the seed and the frame index:
// frames can be made in any order, and the same inputs give identical bytes.
//
// Instance ids in BopFrame::instances: 1 table, 2 floor, 10 + k the k-th object, 100 + k clutter,
// 200 + k hands, 300 + k occluders (kInstance* below).
//
// Thread safety: frame() is const and may be called from several threads at once;
// set_projector_image() must not run concurrently with frame().
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "io/bop_scene.hpp"
#include "sim/hand.hpp"
#include "sim/rasterizer.hpp"
#include "sim/scenario.hpp"
#include "sim/textures.hpp"

namespace flowput::sim {

inline constexpr std::uint16_t kInstanceTable = 1, kInstanceFloor = 2, kInstanceObject = 10, kInstanceClutter = 100,
                               kInstanceHand = 200, kInstanceOccluder = 300;

// The camera model of the Kinect v2 depth/IR sensor the simulator uses by default (unit
// 196605135147 of shared/data/kinect2_calib, values copied here).
CameraModel kinect_v2_camera();

// Where the moving things are at one instant (the table frame).
struct SceneState {
  double time_s = 0;
  std::vector<Pose> T_table_object;        // per scenario object
  std::vector<bool> object_moving;
  std::vector<std::optional<HandPose>> hands;  // nullopt: the hand is away
  std::vector<TouchContactGt> contacts;    // fingertips touching or hovering over a target
  std::vector<Pose> T_table_occluder;      // per occluder
  std::vector<Eigen::Vector3f> texture_items = {};  // per table texture item (scenario order): x, y (metres), angle (radians)
};

// Run-time replacements of what the scenario says, for live sources that API clients drive
// (sensor::SimSource). Keys are scenario indices (objects[k], hands[h]). An overridden object
// stands at its pose instead of following its path or static pose; hands carrying it, touches
// aimed at it and occluders covering it follow it. An overridden hand is at its pose (nullopt:
// away from the table) instead of following its timeline, and reports no contact ground truth.
struct SceneOverrides {
  std::map<size_t, Pose> T_table_object;
  std::map<size_t, std::optional<HandPose>> hands;
  bool empty() const { return T_table_object.empty() && hands.empty(); }
};

// Where the arm of hand `h` leads to (beyond its table edge, 30 cm up) when its finger is at
// `target` (table frame): the HandPose::shoulder the simulator gives that hand.
Eigen::Vector3f shoulder_position(const Scenario& scenario, const HandSpec& h, const Eigen::Vector3f& target);

class Simulator {
 public:
  // Loads the models and builds the table. Throws InputError for missing or broken model files
  // and touch targets that cannot be found on their object (a ray that misses).
  explicit Simulator(Scenario scenario);
  ~Simulator();

  const Scenario& scenario() const { return scenario_; }
  int num_frames() const { return scenario_.frames; }
  const CameraModel& depth_camera() const { return camera_.model; }
  const Pose& T_table_camera() const { return camera_.T_world_camera; }
  const CameraModel& projector_camera() const { return projector_.model; }
  const Pose& T_table_projector() const { return projector_.T_world_camera; }
  // The models as loaded (object frame, metres), one per scenario object, not subdivided.
  const std::vector<TriangleMesh>& object_models() const { return models_; }
  const SurfaceTexture& table_texture() const { return texture_; }
  // The geometry of scenario hand `hand` (HandSpec::shape and finger_width, drawn from the seed:
  // hand_geometry_for). Throws std::out_of_range for a hand beyond the scenario's.
  const HandGeometry& hand_geometry(size_t hand) const;

  // Ground truth of the table top: its height (metres, table frame z) at table point (x, y)
  // (metres): the warp of the real_desk preset's desk errors (sim/desk_errors.hpp: TableWarp),
  // 0 on an ideal plane table (desk errors or noise off).
  float table_top_height(float x_m, float y_m) const;
  // Ground truth of the clutter (scenario order): each item's pose in the table frame, resting on
  // the table top (on its warp with desk errors; sim/table_rest.hpp).
  const std::vector<Pose>& T_table_clutter() const;

  // The scene description for a BOP writer; model files named models/obj_%06d.ply.
  BopSceneInfo scene_info() const;

  // Region names for the contact ground truth on scenario object k: the namer gets the contact
  // point (object frame, metres) and the touched triangle (-1 when unknown) and returns the
  // region's name ("" = none). Without one, TouchContactGt::region stays empty. The simulator
  // does not read region files (sim::region_file() says where a scenario's are; touch parses
  // them). Throws std::out_of_range for k beyond the scenario's objects.
  using RegionNamer = std::function<std::string(const Eigen::Vector3f& point_object, int triangle)>;
  void set_region_namer(size_t k, RegionNamer namer);

  SceneState state_at(double time_s) const { return state_at(time_s, {}); }
  // With run-time overrides; keys out of range are std::out_of_range.
  SceneState state_at(double time_s, const SceneOverrides& overrides) const;
  BopFrame frame(int index) const;
  // The same into `out`, reusing its image buffers: for loops over many frames.
  void frame(int index, BopFrame& out) const { frame(index, {}, out); }
  // Frame `index` (at time index / fps, past num_frames() too) with run-time overrides.
  void frame(int index, const SceneOverrides& overrides, BopFrame& out) const;

  // What a camera anywhere sees at `time_s`: the colour image lit by the room and the projector,
  // with frame()'s shading but no sensor noise, e.g. a user's-eye view of the projection. Slower
  // than frame(): nothing is pre-rendered for an arbitrary camera (about a frame's time per
  // 0.2 megapixels on one core). Const and thread-safe like frame().
  ColorImage view(const CameraModel& camera, const Pose& T_table_camera, double time_s) const { return view(camera, T_table_camera, time_s, {}); }
  // The same with run-time overrides (as frame()'s), so that the view shows what the sensors saw.
  ColorImage view(const CameraModel& camera, const Pose& T_table_camera, double time_s, const SceneOverrides& overrides) const;

  // What the projector shows from now on (projector pixels; resized when its size differs).
  void set_projector_image(const ColorImage& image);

 private:
  struct Impl;
  Scenario scenario_;
  std::vector<TriangleMesh> models_;
  SurfaceTexture texture_;
  RenderCamera camera_;
  RenderCamera projector_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace flowput::sim
