#pragma once
// What an application sees of one frame and what it asks FlowPut to show (§6). Applications are
// plain classes: FlowPut's per-frame results in (tracked objects, touch events with regions, the
// elements' last layout), content out (UI elements to lay out, object looks, context layers) —
// no simulator, no renderer, no files, so the same class can run in the demo loop, in a test, or
// behind the server. Frames and units: table frame, metres, seconds.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/pose.hpp"
#include "render/scene.hpp"
#include "touch/touch_tracker.hpp"

namespace flowput::apps {

struct AppObject {
  int id = 0;                       // perception's stable track id
  std::string model;                // model name
  Pose T_table_object = Pose::Identity();
  bool moving = false;
};

struct AppTouch {
  int touch_id = 0;
  touch::TouchPhase phase = touch::TouchPhase::down;
  bool on_object = false;           // false: on the table
  int object_id = 0;                // AppObject::id when on_object
  std::string region;               // the touch region hit on the object ("" = none)
  Eigen::Vector3f position_table = Eigen::Vector3f::Zero();
  Eigen::Vector3f position_object = Eigen::Vector3f::Zero();
};

// Where an element was shown in the last frame (from the layout), for touches on elements.
struct ShownElement {
  std::string id;
  Eigen::Vector2f centre = Eigen::Vector2f::Zero();  // table frame, metres
  Eigen::Vector2f size = Eigen::Vector2f::Zero();    // metres, after scaling
  float angle = 0;                                   // radians
  // The point in element coordinates (0..1 across, 0..1 down from its first image row), or
  // (-1, -1) when p lies outside it.
  Eigen::Vector2f local(const Eigen::Vector2f& p_table) const;
};

struct AppFrame {
  double time_s = 0;
  std::vector<AppObject> objects;
  std::vector<AppTouch> touches;        // this frame's touch events
  std::vector<ShownElement> shown;      // the elements as laid out in the previous frame
};

// A UI element the application wants on the table: the layout places it near its anchor.
struct AppElement {
  std::string id;
  Eigen::Vector2f size = Eigen::Vector2f(0.10f, 0.075f);  // metres at scale 1
  int object_id = 0;                                     // the object it belongs to (0: the table)
  Eigen::Vector3f anchor = Eigen::Vector3f::Zero();      // object frame (table frame for object 0)
  render::ImagePtr image;
  bool pinned = false;                                   // stays where it is shown
  bool leader = true;                                    // a leader line to its anchor
  int priority = 0;
  float s_min = 0.6f;                                    // smallest scale it may shrink to
};

// How an object is lit.
struct ObjectLook {
  int object_id = 0;
  render::ImagePtr texture;                    // over the object's top view (first row at +y)
  std::vector<render::Rgba8> triangle_colours; // per mesh triangle (overrides nothing when empty)
  // A context layer around the object, clipped by its maximum-space contour (§5.3): this image
  // laid on the table centred on the object, turned with it, `context_size` metres wide and high.
  render::ImagePtr context;
  Eigen::Vector2f context_size = Eigen::Vector2f(0.6f, 0.6f);
};

// Something the application did, for the demo's events summary.
struct AppEvent {
  double time_s = 0;
  std::string kind;    // e.g. "photo shown", "pinned", "palette opened", "painted"
  std::string detail;  // e.g. the landmark or region name
};

struct AppOutput {
  std::vector<AppElement> elements;
  std::vector<ObjectLook> looks;
  std::vector<AppEvent> events;  // new in this update
};

class App {
 public:
  virtual ~App() = default;
  virtual std::string name() const = 0;
  virtual AppOutput update(const AppFrame& frame) = 0;
  // A scripted user action by name (e.g. "pin peak"); false when the app does not know it.
  virtual bool act(const std::string& action, double time_s) = 0;
};

}  // namespace flowput::apps
