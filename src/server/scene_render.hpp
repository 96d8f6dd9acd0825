#pragma once
// What the projector shows, built from the running system's latest state (issue 7's renderer fed
// by issue 6's API): the tracked objects with their textures (or colours per touch region) at
// their latest poses, the UI elements as quads at their layout placements with leader lines to
// their anchors, the context layers clipped by their maximum-space contours, touch dots.
//
// Objects without content are not drawn (no light on them); a context layer is drawn only once
// its clip contour exists (so it never spills past the free surface).
// Pure function over copies of the state; thread-safe.
#include <functional>
#include <string>
#include <vector>

#include "render/scene.hpp"
#include "server/event.hpp"
#include "server/layout_worker.hpp"
#include "server/scene_state.hpp"

namespace flowput::server {

struct RenderDotSpec {
  Eigen::Vector3f p_table = Eigen::Vector3f::Zero();
};

// `region_of(model_id, point_object, triangle)`: the touch region a triangle (its centroid) lies
// in, "" for none — for colours per region (triangles in no coloured region stay dark).
using RegionOf = std::function<std::string(int, const Eigen::Vector3f&, int)>;
render::RenderScene build_render_scene(const SceneState& scene, const LayoutWorker& worker, const std::vector<ObjectInfo>& objects,
                                       double time_s, const std::vector<RenderDotSpec>& touches = {}, const RegionOf& region_of = {});

}  // namespace flowput::server
