#pragma once
// What the renderer draws, in the table frame (metres, z up, z = 0 the table top): a plain
// description with no dependency on layout or perception, so that any of them (or an application
// over the API) can fill it. Images are shared and immutable: the renderer keeps a GPU copy of each
// image while a RenderScene still refers to it (keyed by the shared_ptr, so an image that is
// changed must be a new image).
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "core/image.hpp"
#include "core/mesh.hpp"
#include "core/pose.hpp"

namespace flowput::render {

struct Rgba8 {
  std::uint8_t r = 0, g = 0, b = 0, a = 255;
  friend bool operator==(const Rgba8&, const Rgba8&) = default;
};
using RgbaImage = Image<Rgba8>;
using ImagePtr = std::shared_ptr<const RgbaImage>;

// An RGB image as an opaque RGBA one.
RgbaImage to_rgba(const ColorImage& rgb);
ColorImage to_rgb(const RgbaImage& rgba);

// A tracked object with its projection-mapped texture. Its appearance is, in order of
// precedence: `texture` sampled at the mesh's per-vertex UVs (TriangleMesh::uv, v = 0 the image's
// first row) — or at `uv` when the mesh has none —, then `triangle_colours` (one per triangle,
// e.g. a colour per touch region), then `colour`. `texture` is multiplied by `colour`.
struct RenderObject {
  const TriangleMesh* mesh = nullptr;   // must outlive the render call
  Pose T_table_object = Pose::Identity();  // measured at RenderScene::time_s
  // Motion at that time, for latency prediction (RendererConfig::predict): table frame.
  Eigen::Vector3f velocity = Eigen::Vector3f::Zero();  // m/s of the object's origin
  float yaw_rate = 0;                   // rad/s about the table's z axis through the origin
  ImagePtr texture;
  std::vector<Eigen::Vector2f> uv;      // per vertex, when the mesh has none
  std::vector<Rgba8> triangle_colours;  // per triangle
  Rgba8 colour{255, 255, 255, 255};
};

// A straight band on the surface (metres), e.g. a leader line from an element to its anchor.
struct RenderLine {
  Eigen::Vector3f a = Eigen::Vector3f::Zero(), b = Eigen::Vector3f::Zero();  // table frame
  float width_m = 0.002f;
  Rgba8 colour{255, 255, 255, 255};
};

// A UI element: an image on the table (z = 0), a rectangle `size_m` centred at `centre`, turned by
// `angle` (radians, counter-clockwise seen from above) — at angle 0 its first image row is the
// edge at +y (the far edge, so it reads upright for the user at the south edge).
struct RenderQuad {
  Eigen::Vector2f centre = Eigen::Vector2f::Zero();  // table frame, metres
  Eigen::Vector2f size_m = Eigen::Vector2f(0.1f, 0.1f);
  float angle = 0;
  ImagePtr image;                       // null: a plain rectangle of `colour`
  Rgba8 colour{255, 255, 255, 255};     // multiplies the image
  std::optional<RenderLine> leader;     // drawn under the quad
};

// A context layer: an image on the table placed like a quad, drawn only inside `clip` (a closed
// polygon in table coordinates, e.g. the sampled Bézier contour of the maximum-space layer; any
// simple or self-intersecting polygon, even-odd rule). Empty clip: the whole rectangle.
struct RenderLayer {
  RenderQuad placement;
  std::vector<Eigen::Vector2f> clip;    // table frame, metres
};

// Touch feedback (§8.3): a filled disc of `radius_m` around a touch point, drawn on top of
// everything, facing the projector.
struct RenderDot {
  Eigen::Vector3f p_table = Eigen::Vector3f::Zero();
  float radius_m = 0.006f;
  Rgba8 colour{255, 255, 255, 255};
};

// Draw order: objects (depth-tested), layers, lines, quads with their leader lines, dots.
struct RenderScene {
  std::vector<RenderObject> objects;
  std::vector<RenderLayer> layers;
  std::vector<RenderLine> lines;
  std::vector<RenderQuad> quads;
  std::vector<RenderDot> dots;
  double time_s = 0;                    // when the object poses were measured (sensor time)
};

}  // namespace flowput::render
