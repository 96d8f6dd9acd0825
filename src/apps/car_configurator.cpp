#include "apps/car_configurator.hpp"

#include <algorithm>
#include <sstream>

#include "apps/content.hpp"
#include "core/error.hpp"

namespace flowput::apps {

CarConfigurator::CarConfigurator(const TriangleMesh& mesh, touch::RegionSet regions, CarConfiguratorConfig cfg)
    : regions_(std::move(regions)), cfg_(std::move(cfg)) {
  if (cfg_.palette.empty()) throw InputError("CarConfiguratorConfig.palette", "needs at least one colour");
  for (const auto& tri : mesh.triangles) {
    const Eigen::Vector3f c = (mesh.vertices[tri[0]] + mesh.vertices[tri[1]] + mesh.vertices[tri[2]]) / 3.0f;
    const std::string r = regions_.region_at(c, -1, static_cast<int>(&tri - mesh.triangles.data()));
    int idx = -1;
    for (size_t k = 0; k < regions_.regions.size(); ++k)
      if (regions_.regions[k].name == r) idx = static_cast<int>(k);
    triangle_region_.push_back(idx);
  }
  const Aabb b = mesh.bounds();
  info_anchor_ = {b.center().x(), b.center().y(), b.max.z()};
  std::vector<render::Rgba8> swatches;
  for (const auto& [n, c] : cfg_.palette) swatches.push_back(c);
  palette_image_ = palette_card("touch a colour", swatches, 320, 120);
  refresh_info();
}

std::string CarConfigurator::colour_of(const std::string& region) const {
  const auto it = painted_.find(region);
  return it == painted_.end() ? "" : it->second;
}

std::vector<render::Rgba8> CarConfigurator::triangle_colours() const {
  std::vector<render::Rgba8> out(triangle_region_.size(), cfg_.base);
  for (size_t t = 0; t < triangle_region_.size(); ++t) {
    if (triangle_region_[t] < 0) continue;
    const std::string c = colour_of(regions_.regions[static_cast<size_t>(triangle_region_[t])].name);
    for (const auto& [n, col] : cfg_.palette)
      if (n == c) out[t] = col;
  }
  return out;
}

void CarConfigurator::refresh_info() {
  std::vector<std::string> lines;
  for (const auto& r : regions_.regions) {
    const std::string c = colour_of(r.name);
    lines.push_back(r.name + ": " + (c.empty() ? "white" : c));
  }
  info_image_ = text_card("Toy car", lines, 320, 200);
  colours_cache_ = triangle_colours();
}

void CarConfigurator::select(const std::string& region, const Eigen::Vector3f& anchor, double t, std::vector<AppEvent>& ev) {
  selected_ = region;
  palette_anchor_ = anchor;
  opened_at_ = t;
  ev.push_back({t, "palette opened", region});
}

void CarConfigurator::paint(size_t swatch, double t, std::vector<AppEvent>& ev) {
  if (selected_.empty() || swatch >= cfg_.palette.size()) return;
  painted_[selected_] = cfg_.palette[swatch].first;
  ev.push_back({t, "painted", selected_ + " " + cfg_.palette[swatch].first});
  selected_.clear();
  refresh_info();
}

bool CarConfigurator::act(const std::string& action, double time_s) {
  std::istringstream in(action);
  std::string verb, arg;
  in >> verb >> arg;
  if (verb == "select") {
    if (std::none_of(regions_.regions.begin(), regions_.regions.end(), [&](const touch::TouchRegion& r) { return r.name == arg; })) return false;
    select(arg, info_anchor_, time_s, pending_);
    return true;
  }
  if (verb == "paint")
    for (size_t k = 0; k < cfg_.palette.size(); ++k)
      if (cfg_.palette[k].first == arg && !selected_.empty()) {
        paint(k, time_s, pending_);
        return true;
      }
  return false;
}

AppOutput CarConfigurator::update(const AppFrame& frame) {
  AppOutput out;
  out.events = std::move(pending_);
  pending_.clear();
  const AppObject* car = nullptr;
  for (const auto& o : frame.objects)
    if (o.model == cfg_.model && (!car || o.id == car_id_)) car = &o;
  if (!car) return out;
  if (!seen_ || car->id != car_id_) out.events.push_back({frame.time_s, "car recognised", "track " + std::to_string(car->id)});
  seen_ = true;
  car_id_ = car->id;
  for (const auto& t : frame.touches) {
    if (t.phase != touch::TouchPhase::down) continue;
    if (t.on_object && t.object_id == car_id_ && !t.region.empty()) {
      select(t.region, t.position_object, frame.time_s, out.events);
      continue;
    }
    // A swatch counts once the palette has been up for a moment: the finger that opened it, lifting
    // off beside the car, does not pick a colour.
    if (t.on_object || selected_.empty() || frame.time_s - opened_at_ < cfg_.settle_s) continue;
    for (const auto& s : frame.shown)
      if (s.id == "palette") {
        const Eigen::Vector2f l = s.local(t.position_table.head<2>());
        if (l.x() < 0 || l.y() < 0.3f) continue;  // off the palette, or on its title
        paint(std::min(cfg_.palette.size() - 1, static_cast<size_t>(l.x() * static_cast<float>(cfg_.palette.size()))), frame.time_s, out.events);
      }
  }
  ObjectLook look;
  look.object_id = car_id_;
  look.triangle_colours = colours_cache_;
  out.looks.push_back(look);
  AppElement info;
  info.id = "info";
  info.size = cfg_.info_size;
  info.object_id = car_id_;
  info.anchor = info_anchor_;
  info.image = info_image_;
  info.priority = 0;
  out.elements.push_back(info);
  if (!selected_.empty()) {
    AppElement p;
    p.id = "palette";
    p.size = cfg_.palette_size;
    p.object_id = car_id_;
    p.anchor = palette_anchor_;
    p.image = palette_image_;
    p.priority = 1;
    p.s_min = 0.9f;  // swatches must stay big enough for a fingertip
    out.elements.push_back(p);
  }
  return out;
}

}  // namespace flowput::apps
