#include "server/scene_render.hpp"

#include <cmath>

#include "core/angles.hpp"
#include "layout/costs.hpp"
#include "layout/picture.hpp"
#include "server/runtime.hpp"

namespace flowput::server {

render::RenderScene build_render_scene(const SceneState& scene, const LayoutWorker& worker, const std::vector<ObjectInfo>& objects,
                                       double time_s, const std::vector<RenderDotSpec>& touches, const RegionOf& region_of) {
  render::RenderScene out;
  out.time_s = time_s;
  const std::map<int, ObjectContent> contents = scene.contents();
  const std::map<int, std::vector<Eigen::Vector2f>> clips = scene.layer_clips();
  for (const ObjectInfo& o : objects) {
    const auto own = contents.find(o.object_id);
    const auto model = contents.find(SceneState::model_key(o.model_id));
    const ObjectContent* c = nullptr;
    if (own != contents.end() && (own->second.texture || !own->second.region_colours.empty())) c = &own->second;
    else if (model != contents.end()) c = &model->second;
    const auto mesh = worker.mesh(o.model_id);
    if (c && mesh) {
      render::RenderObject ro;
      ro.mesh = mesh.get();  // the worker keeps every registered mesh for the server's lifetime
      ro.T_table_object = o.T_table_object;
      ro.velocity = o.velocity;
      ro.yaw_rate = o.yaw_rate;
      if (c->texture && !mesh->uv.empty()) {
        ro.texture = c->texture;
      } else if (!c->region_colours.empty()) {
        ro.triangle_colours.assign(mesh->triangles.size(), render::Rgba8{0, 0, 0, 255});
        for (size_t t = 0; t < mesh->triangles.size() && region_of; ++t) {
          const auto& tri = mesh->triangles[t];
          const Eigen::Vector3f centroid = (mesh->vertices[tri[0]] + mesh->vertices[tri[1]] + mesh->vertices[tri[2]]) / 3;
          const auto it = c->region_colours.find(region_of(o.model_id, centroid, static_cast<int>(t)));
          if (it != c->region_colours.end()) ro.triangle_colours[t] = it->second;
        }
      }
      if (ro.texture || !ro.triangle_colours.empty()) out.objects.push_back(std::move(ro));
    }
    if (own != contents.end() && own->second.layer) {
      const auto clip = clips.find(o.object_id);
      if (clip == clips.end() || clip->second.size() < 3) continue;
      render::RenderLayer l;
      l.placement.centre = o.T_table_object.translation().head<2>();
      l.placement.size_m = Eigen::Vector2f(static_cast<float>(own->second.layer->width * own->second.layer_metres_per_pixel),
                                           static_cast<float>(own->second.layer->height * own->second.layer_metres_per_pixel));
      l.placement.angle = yaw_of(o.T_table_object) + static_cast<float>(own->second.layer_yaw);
      l.placement.image = own->second.layer;
      l.clip = clip->second;
      out.layers.push_back(std::move(l));
    }
  }
  const LayoutReport lr = scene.layout();
  for (const ElementSpec& e : scene.elements()) {
    const auto p = std::find_if(lr.placements.begin(), lr.placements.end(), [&](const Placement& x) { return x.id == e.id; });
    if (p == lr.placements.end() || !p->visible) continue;
    render::RenderQuad q;
    q.centre = p->centre;
    q.size_m = e.size * p->scale;
    q.angle = p->angle;
    q.image = e.content;
    if (e.draw_line) {
      layout::Element le;
      le.width = e.size.x(), le.height = e.size.y();
      const layout::RotatedRect r = layout::element_rect(le, {p->centre.x(), p->centre.y(), p->scale, p->angle});
      const Eigen::Vector2f end = layout::leader_end(r, p->anchor_table);
      render::RenderLine line;
      line.a = Eigen::Vector3f(p->anchor_table.x(), p->anchor_table.y(), 0);
      line.b = Eigen::Vector3f(end.x(), end.y(), 0);
      q.leader = line;
    }
    out.quads.push_back(std::move(q));
  }
  for (const RenderDotSpec& t : touches) {
    render::RenderDot d;
    d.p_table = t.p_table;
    out.dots.push_back(d);
  }
  return out;
}

render::RenderScene Runtime::render_scene() const {
  const auto snap = worker_->latest();
  std::vector<RenderDotSpec> dots;
  {
    std::lock_guard lock(status_mutex_);
    for (const Eigen::Vector3f& p : touch_points_) dots.push_back({p});
  }
  // Colours per touch region: the region's triangles, from the model's registered regions.
  const std::vector<ModelInfo> models = registry_.list();
  auto region_of = [&](int model_id, const Eigen::Vector3f& p, int triangle) -> std::string {
    for (const ModelInfo& m : models)
      if (m.id == model_id) return m.regions.region_at(p, -1, triangle);
    return {};
  };
  return build_render_scene(*scene_, *worker_, tracked_objects(), snap ? snap->time_s : 0.0, dots, region_of);
}

}  // namespace flowput::server
