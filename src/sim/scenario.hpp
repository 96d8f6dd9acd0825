#pragma once
// Scenarios: what is on the simulated table and what happens there, read from a YAML file
// (format: docs/SCENARIOS.md). Every field has a default; unknown keys are errors naming the file,
// line and key. Units: metres, seconds, degrees only where a key says `_deg`.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/image.hpp"
#include "sim/depth_noise.hpp"
#include "sim/textures.hpp"

namespace flowput::sim {

struct CameraSpec {
  // "kinect_v2": 512×424, fx ≈ fy ≈ 366, the distortion of a real unit (shared/data/kinect2_calib
  // 196605135147, copied into the defaults so that nothing depends on that folder at run time).
  std::string model = "kinect_v2";
  Eigen::Vector3f position = Eigen::Vector3f(0.0f, -0.05f, 0.95f);  // table frame, metres
  Eigen::Vector3f look_at = Eigen::Vector3f(0.0f, 0.0f, 0.0f);
  DepthNoiseConfig noise = default_depth_noise();  // `preset` in the file starts from another
};

struct ProjectorSpec {
  bool enabled = true;
  int width = 1280, height = 800;
  float fov_x_deg = 28.0f;          // throw ratio ≈ 2: covers ≈ 1.2 m from 2.35 m
  Eigen::Vector3f position = Eigen::Vector3f(0.0f, -0.10f, 2.35f);  // §7: 2.35 m above the table
  Eigen::Vector3f look_at = Eigen::Vector3f(0.0f, 0.0f, 0.0f);
  std::string image;                // "", "white", "grid" or an image file (relative to the scenario)
  float brightness = 1.0f;          // 1 = a projector as bright as the room light on white paper
  // Lens distortion k1 k2 p1 p2 k3 (OpenCV's model, unitless; |k| < 1): the light leaves through
  // the distorted projector model, as a real lens sends it. Zero: a pinhole projector.
  Eigen::Matrix<float, 5, 1> distortion = Eigen::Matrix<float, 5, 1>::Zero();
};

struct PathSpec {
  std::vector<Eigen::Vector2f> waypoints;  // table frame; or the preset below
  // Per waypoint (objects only, e.g. carried by a hand): metres above the table and a tilt in
  // degrees about the object's own x axis, written [x, y, height] or [x, y, height, tilt_deg].
  // Empty: the path stays on the table.
  std::vector<float> heights, tilts_deg;
  std::string preset;                      // "paper_215cm": §8.2's test path
  float speed = 0.10f;                     // m/s
  float start = 0.0f;                      // seconds
  float yaw_offset_deg = 0.0f;             // object's heading relative to the direction of travel
};

// One still rest of an object (ObjectSpec::rests): where it lies and on which side.
struct RestSpec {
  Eigen::Vector3f pose = Eigen::Vector3f::Zero();     // x, y (metres), yaw (degrees)
  // Roll about the object's x axis, then pitch about its y axis (degrees), applied before the
  // yaw: [90, 0] lays an object on its side. The lowest point of the tilted model is put on the
  // table (no physics: the scenario says which rests are stable).
  Eigen::Vector2f tilt_deg = Eigen::Vector2f::Zero();
  float duration = 1.0f;                              // seconds at this rest
};

struct ObjectSpec {
  std::string name;                 // unique in the scenario
  std::string model;                // a shipped shape name (sim --list-shapes) or a mesh file
  std::string unit = "m";           // for mesh files
  Rgb8 color{235, 235, 228};        // white PLA
  Eigen::Vector3f pose = Eigen::Vector3f::Zero();  // x, y (metres), yaw (degrees) when static
  std::optional<PathSpec> path;
  // Instead of `pose` and `path`: a sequence of rests from t = 0, one after the other, the last
  // kept to the end (a user turning the object or laying it on another side, e.g. to scan it).
  std::vector<RestSpec> rests;
  bool symmetric = false;
  // A touch-region file (docs/TOUCH.md) naming the regions of the contact ground truth on this
  // object (relative to the scenario). "": the shipped scenarios/regions/<model>.regions.json
  // when the model is a shipped shape that has one (region_file()).
  std::string regions;
};

struct ClutterSpec {
  std::string model;
  std::string unit = "m";
  Rgb8 color{60, 60, 65};
  Eigen::Vector3f pose = Eigen::Vector3f::Zero();  // x, y, yaw_deg
};

// One touch (or hover) of a hand's index finger.
struct TouchSpec {
  std::string target = "table";     // "table" or an object's name
  // Where, in the target's frame (the table frame for "table"): the first hit of a ray.
  // `top: [x, y]` casts straight down; `side: {at: [x, y, z], dir: [dx, dy]}` casts horizontally
  // from `at` along dir; `ray: {from, dir}` is the general form.
  Eigen::Vector3f ray_from = Eigen::Vector3f::Zero();
  Eigen::Vector3f ray_dir = -Eigen::Vector3f::UnitZ();
  float start = 0.5f;               // seconds: the moment of contact
  float dwell = 1.0f;               // seconds in contact
  float gap = 0.0f;                 // metres between fingertip and surface: 0 touches, > 0 hovers
  std::optional<Eigen::Vector3f> approach;  // finger direction at contact (table frame); default: from the normal and the arm
};

struct HandSpec {
  std::string name;
  std::string side = "south";       // table edge the arm comes from: south (the user), north, east, west
  float offset = 0.0f;              // metres along that edge from the touch (right-handed users: +)
  std::vector<TouchSpec> touches;
  std::string carry;                // an object's name: the hand holds it...
  float carry_start = -1e9f;        // ...from this time (seconds; default: the whole run)...
  float carry_end = 1e9f;           // ...until this one; the hand is out of view before and after
  // The index finger (sim/hand.hpp): "finger" (phalanges bent at the joints, tapered, flattened,
  // with a nail) or "capsule" (the shape the touch detector fits). The capsule stays the
  // scenarios' default until the detector meets its targets on the finger (docs/TOUCH.md,
  // "Random touch benchmark", which uses the finger); `shape: finger` opts in.
  std::string shape = "capsule";
  float finger_width = 0.0f;        // metres; 0: drawn per hand and seed from 14–20 mm (finger), 16 mm (capsule)
};

struct OccluderSpec {
  std::string object;               // the object it covers (it follows the object)
  float share = 0.5f;               // 0..1 of the object's top-view area covered
  float height_above = 0.03f;       // metres above the object's top
  float start = 0.0f;               // seconds: out of view before, in place from then on (§8.2: it came after the first recognition)
};

struct TableSpec {
  TableTextureSpec texture;         // size and appearance
  float height = 0.75f;             // metres from the floor to the table top
};

struct Scenario {
  std::string name;
  std::string description;
  float fps = 30.0f;
  int frames = 90;
  std::uint64_t seed = 1;
  TableSpec table;
  CameraSpec camera;
  ProjectorSpec projector;
  std::vector<ObjectSpec> objects;
  std::vector<ClutterSpec> clutter;
  std::vector<HandSpec> hands;
  std::vector<OccluderSpec> occluders;
  std::filesystem::path base_dir;   // relative model and image paths resolve against this
};

// Throws InputError naming the file, line and key for malformed files, unknown keys, wrong types,
// out-of-range values and dangling references (a touch on an object that does not exist).
// `overrides` are "key.path[index].key=value" assignments applied to the file's YAML before it is
// read (the value is YAML: a number, a string, a list), e.g. "occluders[0].share=0.3" or
// "objects[0].path.speed=0.25"; a path through a list index that does not exist is an error.
Scenario load_scenario(const std::filesystem::path& file, const std::vector<std::string>& overrides = {});
Scenario parse_scenario(const std::string& yaml_text, const std::string& where,
                        const std::filesystem::path& base_dir = ".", const std::vector<std::string>& overrides = {});

// The touch-region file of scenario object k: its `regions` resolved against the scenario's
// folder, else the shipped scenario_dir()/regions/<model>.regions.json when that exists, else
// empty. The simulator does not read it (the format is touch's): callers that want region names
// in the contact ground truth parse it and hand the simulator a namer (Simulator::set_region_namer).
std::filesystem::path region_file(const Scenario& s, size_t k);

// The shipped scenarios (scenarios/*.yaml in the source tree, or FLOWPUT_SCENARIO_DIR).
std::filesystem::path scenario_dir();
std::vector<std::string> shipped_scenarios();
// A name of a shipped scenario or a path to a YAML file.
std::filesystem::path resolve_scenario(const std::string& name_or_path);

}  // namespace flowput::sim
