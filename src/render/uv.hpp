#pragma once
// Texture coordinates for meshes that come without them.
#include <Eigen/Core>
#include <vector>

#include "core/mesh.hpp"

namespace flowput::render {

// Per-vertex UVs over the mesh's top view (model x–y bounds): u along +x from 0 at the smallest x
// to 1 at the largest, v = 0 at the largest y and 1 at the smallest, so an image drawn first row
// at the top lies on the model as it is seen from above. A mesh flat in x or y gets 0 there.
std::vector<Eigen::Vector2f> top_view_uv(const TriangleMesh& mesh);

}  // namespace flowput::render
