#pragma once
// The simulated table's appearance seen from above, in the table frame (metres): visible albedo
// and near-IR reflectance, with printed documents and dark notebooks on it — the clutter that
// the projectability map (§5.1: colour edges, darkness) has to cope with.
//
// Pixel (i, j) covers the square centred at origin + (i, j)·metres_per_pixel: columns run along
// table +x, rows along table +y (so an image viewer shows the table mirrored top to bottom).
// Generators are deterministic: the same arguments give identical images on every platform.
// Thread safety: value types and pure functions; concurrent reads of a SurfaceTexture are safe.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/image.hpp"

namespace flowput::sim {

struct SurfaceTexture {
  ColorImage albedo;                 // sRGB albedo under white light
  Image<std::uint8_t> ir_albedo;     // near-IR reflectance, 0 (black) .. 255 (white)
  float metres_per_pixel = 0.001f;
  Eigen::Vector2f origin = Eigen::Vector2f::Zero();  // table-frame x, y of pixel (0, 0)'s centre

  // Bilinear in sRGB values; positions outside the image take the nearest edge pixel.
  // Precondition: not empty.
  Rgb8 sample(float x, float y) const;
  std::uint8_t sample_ir(float x, float y) const;
};

// Light wood covering [-size_x/2, size_x/2] × [-size_y/2, size_y/2] (metres), grain along x,
// planks ≈ 20 cm wide. In IR wood is bright (≈ 200) and its grain nearly invisible.
SurfaceTexture wood_table(float size_x, float size_y, float metres_per_pixel, std::uint64_t seed);

// Plain white (matte paint or laminate) table of the same extent.
SurfaceTexture white_table(float size_x, float size_y, float metres_per_pixel);

// Pastes a white sheet (e.g. A4 = 0.210 × 0.297 m) centred at `centre`, its own x axis turned by
// `angle` (radians, counter-clockwise from table x), printed with rows of glyph-like text marks
// (2.5 mm glyphs on a 6 mm line pitch, 2 cm margins) and, for most seeds, a framed bar chart.
// The ink is laser toner, which is carbon black and absorbs near IR: the IR image sees the text
// (ink ≈ 25, paper ≈ 235).
void paste_document(SurfaceTexture& texture, const Eigen::Vector2f& centre, float angle,
                    const Eigen::Vector2f& size, std::uint64_t seed);

// Pastes a closed notebook: a smooth, uniform, dark (near black-blue) cover with 5 mm rounded
// corners. Choice: dark in IR too (≈ 30), as carbon-black dyed covers are; some black dyes are
// IR-transparent, but the dark case is the harder one for the IR camera and the lightness map.
void paste_notebook(SurfaceTexture& texture, const Eigen::Vector2f& centre, float angle,
                    const Eigen::Vector2f& size, std::uint64_t seed);

struct TableTextureSpec {
  float size_x = 1.6f, size_y = 1.0f;  // metres, centred on the table origin
  float metres_per_pixel = 0.001f;
  std::string base = "wood";           // "wood" or "white"
  struct Item {
    std::string kind;                  // "document" or "notebook"
    Eigen::Vector2f centre = Eigen::Vector2f::Zero();  // table frame, metres
    float angle = 0;                   // radians
    Eigen::Vector2f size = Eigen::Vector2f(0.210f, 0.297f);  // metres
    // A moving item (a document slid across the table): its centre walks these waypoints
    // (table frame, metres; at least 2; `centre` is ignored) at path_speed from path_start
    // seconds on, keeping its angle; before the start it waits at the first waypoint, after the
    // end at the last. Empty: the item lies still and is baked into the table texture.
    std::vector<Eigen::Vector2f> path = {};
    float path_speed = 0.1f;           // m/s
    float path_start = 0.0f;           // seconds
    bool moves() const { return path.size() >= 2; }
  };
  std::vector<Item> items;             // pasted in order (later ones on top); moving ones lie on top of all still ones
  std::uint64_t seed = 1;
};

// Base plus items; item k gets a seed derived from spec.seed and k. Unknown base or kind, or a
// non-positive size or resolution → std::invalid_argument naming the field.
// Moving items are left out (see Item::path).
SurfaceTexture make_table_texture(const TableTextureSpec& spec);

// Item k alone in its own frame (centred on the origin, angle 0), with the seed it would get in
// make_table_texture: a moving item's appearance. Throws std::invalid_argument like it.
SurfaceTexture make_item_texture(const TableTextureSpec& spec, size_t k);
// Whether a point of the item's own frame (metres from its centre, along its axes) lies on it
// (a notebook's rounded corners excluded).
bool item_covers(const TableTextureSpec::Item& item, const Eigen::Vector2f& local);

// Plain per-object albedo: 3D prints in white PLA.
inline constexpr Rgb8 kWhitePla{236, 234, 228};

}  // namespace flowput::sim
