#pragma once
// The demo applications' pictures, drawn procedurally (nothing shipped, nothing downloaded): the
// relief map's texture from its own heights, the context map around it, the landmarks' "photos",
// text cards. Deterministic. Images are RGBA, first row at the top (+y on the table at angle 0).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/mesh.hpp"
#include "render/scene.hpp"

namespace flowput::apps {

// A hypsometric map of the mesh seen from above (`width` pixels across its x extent): green
// lowlands, brown hills, white peaks, contour lines every `contour_m` metres of height, the lowest
// tenth of the terrain blue (water). The texture the relief map is lit with.
render::ImagePtr relief_texture(const TriangleMesh& mesh, int width = 320, float contour_m = 0.005f);

// The surroundings of the relief (§6.1's context map): lowland terrain, a river and roads, a
// grid, in the texture's palette. `size_px` square.
render::ImagePtr context_map(int size_px = 512, unsigned seed = 7);

// A landmark's photo: a sky, the landmark's silhouette (variant picks its shape), a caption bar.
render::ImagePtr photo(const std::string& caption, int variant, int width = 240, int height = 180);

// A card with a title and lines of text on a dark background.
render::ImagePtr text_card(const std::string& title, const std::vector<std::string>& lines, int width = 320, int height = 200);

// A colour palette: `colours` as swatches in one row under a title.
render::ImagePtr palette_card(const std::string& title, const std::vector<render::Rgba8>& colours, int width = 320, int height = 120);

}  // namespace flowput::apps
