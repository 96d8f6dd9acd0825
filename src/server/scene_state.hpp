#pragma once
// What applications put on the table through the API (issue 6): UI elements (content, anchor,
// size, constraints), object content (textures, colours per touch region, context layers), the
// projectability weights and user mask — and what the background thread made of them (the
// elements' placements, the context layers' clip contours, its timings).
//
// Every change is checked first and refused with a RequestError naming the field and why
// (invalid_argument, not_found); a refused change changes nothing. Limits are in SceneLimits
// (docs/API.md "Limits").
//
// Thread safety: every method may be called from any thread (one mutex); readers get copies
// (images are shared, immutable).
#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "layout/sight.hpp"
#include "render/scene.hpp"
#include "server/event.hpp"
#include "surface/projectability.hpp"
#include "surface/table_grid.hpp"

namespace flowput::server {

struct SceneLimits {
  size_t max_image_bytes = 16u << 20;  // bytes of one image message (PNG file or raw pixels)
  int max_image_side = 4096;           // pixels: width and height each
  float min_element_size = 0.005f;     // metres: an element's width and height each
  float max_element_size = 1.0f;       // metres
  size_t max_elements = 256;
  float max_object_point = 1.5f;       // metres: an anchor's distance from its object's origin
  float max_distance = 2.0f;           // metres: LayoutConstraints.max_distance
  double max_weight = 100;             // layout and projectability weights each 0..this
  int max_priority = 1000;             // |priority|
  float max_layer_extent = 2.0f;       // metres: a context layer's image on the table, each side
};

// An image as the API carries it (geometry.proto Image).
enum class ImageEncoding { unspecified = 0, png = 1, raw_rgba8 = 2, raw_gray8 = 3 };
struct ImageMessage {
  ImageEncoding encoding = ImageEncoding::unspecified;
  int width = 0, height = 0;
  std::string data;
};
// Decodes (PNG: grey, RGB or RGBA, 8 bit; RAW_RGBA8) into straight-alpha RGBA. Throws
// RequestError(invalid_argument) naming `where` for a malformed image or one over the limits.
render::RgbaImage decode_rgba(const ImageMessage& m, const SceneLimits& limits, const std::string& where);
// 8-bit grey (RAW_GRAY8, or a PNG turned grey), same checks.
cv::Mat1b decode_gray(const ImageMessage& m, const SceneLimits& limits, const std::string& where);

// Where an element belongs: a point on a tracked object (object frame, metres) or on the table.
struct ElementAnchor {
  int object_id = 0;                                    // 0: the table
  Eigen::Vector3f point = Eigen::Vector3f::Zero();      // object frame (object_id > 0) or table frame (z ignored)
};

struct ElementSpec {
  std::string id;                     // 1..64 characters of [A-Za-z0-9_.-]
  render::ImagePtr content;           // what it shows
  Eigen::Vector2f size{0.10f, 0.075f};  // metres: width, height at scale 1
  ElementAnchor anchor;
  double max_distance = 0;            // metres from the anchor it may be placed; 0 = no limit
  double w_distance = 1, w_projectability = 1, w_facing = 1, w_stability = 1;  // relative, >= 0
  bool draw_line = false;             // a leader line from the anchor (§6.1)
  double min_scale = 0.6;             // smallest share of `size` it may shrink to
  float facing = 0;                   // radians: the angle that reads upright for its user (0 = south user, +π/2 = east)
  bool pinned = false;
  int priority = 0;
  std::string viewer;                 // whose sight it is laid out in and whom it faces: a viewer's name, "" = the first viewer, "none" = nobody (faces `facing`)
  layout::DockSide dock = layout::DockSide::none;  // the side of its anchor's object it keeps to, as its viewer sees it
};

// Where the layout put an element.
struct Placement {
  std::string id;
  std::string status = "pending";     // placed, shrunk, pinned, hidden, rejected, pending
  std::string reason;                 // why hidden / rejected / on bad surface
  bool visible = false;
  Eigen::Vector2f centre = Eigen::Vector2f::Zero();  // table frame, metres
  float angle = 0;                    // radians about z
  float scale = 1;                    // share of its size
  Eigen::Vector2f anchor_table = Eigen::Vector2f::Zero();  // its anchor now
  std::uint64_t layout_update = 0;    // 0: not laid out yet
};

struct LayoutReport {
  std::vector<Placement> placements;  // in the order elements were put
  std::uint64_t updates = 0;
  std::string status = "no frame yet";
};

// A touch point in an element's own pixels (x right, y down from the content's top-left pixel
// centre), or nullopt when the point is not on the shown element.
std::optional<Eigen::Vector2f> element_pixel(const Placement& p, const ElementSpec& e, const Eigen::Vector2f& point_table);

struct ObjectContent {
  render::ImagePtr texture;                       // sampled at the mesh's UVs
  std::map<std::string, render::Rgba8> region_colours;  // touch region name → colour
  render::ImagePtr layer;                         // context layer image, centred on the object
  double layer_metres_per_pixel = 0;
  double layer_yaw = 0;                           // radians relative to the object's frame
  bool empty() const { return !texture && region_colours.empty() && !layer; }
};

// The background thread's timings and state (status.proto BackgroundStatus).
struct BackgroundReport {
  bool running = false;
  std::uint64_t updates = 0;
  std::int64_t frame = -1;
  double seconds_since_update = -1;
  double map_ms = 0, projectability_ms = 0, layout_ms = 0, max_space_ms = 0, total_ms = 0, median_total_ms = 0;
  size_t elements = 0, hidden = 0;
  int stale_cells = 0;
  // Lines of sight: masks updated since start (the projector's and one per viewer each update),
  // those that took HiddenMask's incremental path, and the tall columns of the held height map
  // (layout/held_heights.hpp) that changed in the last update.
  std::uint64_t sight_masks = 0, sight_incremental = 0;
  int held_changed = 0;
  std::string layout_status = "no frame yet";
  std::string error;
};

class SceneState {
 public:
  explicit SceneState(const surface::TableGrid& grid, SceneLimits limits = {});
  const surface::TableGrid& grid() const { return grid_; }
  const SceneLimits& limits() const { return limits_; }

  // Elements. `known_object`: whether an object id is tracked now (anchors on objects must be).
  // put adds or replaces; update replaces the named fields ("content", "size", "anchor",
  // "constraints", "user_facing_angle", "pinned", "priority"); move sets a new anchor (a pinned
  // element is shown there at once). Each returns the element's latest placement.
  Placement put_element(ElementSpec e, const std::function<bool(int)>& known_object);
  Placement update_element(const ElementSpec& e, const std::vector<std::string>& fields, const std::function<bool(int)>& known_object);
  Placement move_element(const std::string& id, const ElementAnchor& anchor, const std::function<bool(int)>& known_object);
  Placement remove_element(const std::string& id);
  std::vector<ElementSpec> elements() const;
  std::optional<ElementSpec> element(const std::string& id) const;
  LayoutReport layout() const;
  // Frame thread: the touches on the table (object_id 0) that land on a shown element get its id
  // and the element-local pixel (element_pixel above), by the latest placements. Lock-free when
  // there are no touches.
  void annotate_touches(std::vector<TouchInfo>& touches);
  // Whether a touch landed on the element within the last `seconds` (the layout holds it then).
  bool touched_within(const std::string& id, double seconds) const;
  // Increases with every change of the elements (the background thread lays out again at once).
  std::uint64_t elements_version() const;
  // Pinned elements moved by move_element since the last call: id → new anchor (background thread).
  std::map<std::string, ElementAnchor> take_moved_pinned();

  // Object content, keyed by tracked object id (> 0) or, for textures, by model (model_key(id)).
  static int model_key(int model_id) { return -model_id; }
  void set_texture(int key, render::ImagePtr texture);
  void set_region_colours(int key, std::map<std::string, render::Rgba8> colours);
  void set_context_layer(int object_id, render::ImagePtr image, double metres_per_pixel, double yaw);
  // Throws not_found when the object has no content.
  void clear_content(int object_id);
  std::map<int, ObjectContent> contents() const;

  // The people at the table (layout/sight.hpp): elements are laid out where their viewer sees
  // them, facing them. Starts with the south seat of the grid. Throws RequestError
  // (invalid_argument) naming the viewer for an eye outside the room, under the table or not
  // finite, a duplicate or empty name, or an empty list; the viewers before stay then.
  void set_viewers(std::vector<layout::Viewer> viewers);
  std::vector<layout::Viewer> viewers() const;

  // Surface.
  void set_weights(float colour_edges, float darkness, float depth_edges, float user_mask);
  void set_user_mask(cv::Mat1b mask);  // empty: none; else resized to the grid
  surface::ProjectabilityConfig projectability() const;  // the default config with the weights set
  cv::Mat1b user_mask() const;
  std::uint64_t surface_version() const;
  // The last projectability map (P) the background thread computed; empty before the first.
  cv::Mat1b map() const;

  // Written by the background thread.
  void publish(std::vector<Placement> placements, std::uint64_t update, const std::string& status, cv::Mat1b P,
               std::map<int, std::vector<Eigen::Vector2f>> layer_clips, const BackgroundReport& report);
  void set_background(const BackgroundReport& report);
  std::map<int, std::vector<Eigen::Vector2f>> layer_clips() const;
  BackgroundReport background() const;

 private:
  void check_element(const ElementSpec& e, const std::function<bool(int)>& known_object) const;
  Placement placement_locked(const std::string& id) const;

  surface::TableGrid grid_;
  SceneLimits limits_;
  mutable std::mutex mutex_;
  std::vector<ElementSpec> elements_;
  std::map<std::string, Placement> placements_;
  std::map<std::string, ElementAnchor> moved_pinned_;
  std::uint64_t elements_version_ = 1, surface_version_ = 1, updates_ = 0;
  std::string layout_status_ = "no frame yet";
  std::map<int, ObjectContent> contents_;
  surface::ProjectabilityConfig projectability_;
  cv::Mat1b user_mask_, map_;
  std::vector<layout::Viewer> viewers_;
  std::map<int, std::vector<Eigen::Vector2f>> layer_clips_;
  BackgroundReport background_;
  std::chrono::steady_clock::time_point published_at_;
  std::map<std::string, std::chrono::steady_clock::time_point> touched_at_;
};

}  // namespace flowput::server
