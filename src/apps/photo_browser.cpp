#include "apps/photo_browser.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "apps/content.hpp"
#include "core/error.hpp"

namespace flowput::apps {

Eigen::Vector2f ShownElement::local(const Eigen::Vector2f& p) const {
  const Eigen::Vector2f d = p - centre;
  const float c = std::cos(angle), s = std::sin(angle);
  const float u = (c * d.x() + s * d.y()) / size.x() + 0.5f;   // along the width
  const float v = 0.5f - (-s * d.x() + c * d.y()) / size.y();  // down from the first row (+y edge)
  if (u < 0 || u > 1 || v < 0 || v > 1) return {-1, -1};
  return {u, v};
}

PhotoBrowser::PhotoBrowser(std::vector<Landmark> landmarks, render::ImagePtr map_texture, render::ImagePtr context, PhotoBrowserConfig cfg)
    : landmarks_(std::move(landmarks)), texture_(std::move(map_texture)), context_(std::move(context)), cfg_(std::move(cfg)) {
  if (cfg_.max_photos < 1) throw InputError("PhotoBrowserConfig.max_photos", "must be at least 1");
}

std::vector<std::string> PhotoBrowser::shown() const {
  std::vector<std::string> r;
  for (const auto& s : shown_) r.push_back(s.region);
  return r;
}

bool PhotoBrowser::pinned(const std::string& region) const {
  for (const auto& s : shown_)
    if (s.region == region) return s.pinned;
  return false;
}

bool PhotoBrowser::act(const std::string& action, double time_s) {
  std::istringstream in(action);
  std::string verb, region;
  in >> verb >> region;
  if (verb != "pin" && verb != "unpin") return false;
  for (auto& s : shown_)
    if (s.region == region) {
      s.pinned = verb == "pin";
      pending_.push_back({time_s, verb == "pin" ? "pinned" : "unpinned", region});
      return true;
    }
  return false;  // not shown: nothing to pin
}

AppOutput PhotoBrowser::update(const AppFrame& frame) {
  AppOutput out;
  out.events = std::move(pending_);
  pending_.clear();
  const AppObject* relief = nullptr;
  for (const auto& o : frame.objects)
    if (o.model == cfg_.model && (!relief || o.id == relief_id_)) relief = &o;
  if (!relief) return out;  // not on the table (yet): nothing to show
  if (!recognised_ || relief->id != relief_id_) out.events.push_back({frame.time_s, "relief recognised", "track " + std::to_string(relief->id)});
  recognised_ = true;
  relief_id_ = relief->id;

  // A landmark is chosen by a tap: down on its region, up again, the relief still all along (a
  // hand that rests on the relief to carry it is not choosing anything).
  if (relief->moving) taps_.clear();
  for (const auto& t : frame.touches) {
    if (t.phase == touch::TouchPhase::down) {
      if (t.on_object && t.object_id == relief_id_ && !t.region.empty() && !relief->moving) taps_[t.touch_id] = t.region;
      continue;
    }
    if (t.phase != touch::TouchPhase::up) continue;
    const auto tap = taps_.find(t.touch_id);
    if (tap == taps_.end()) continue;
    const std::string region = tap->second;
    taps_.erase(tap);
    const auto lm = std::find_if(landmarks_.begin(), landmarks_.end(), [&](const Landmark& l) { return l.region == region; });
    if (lm == landmarks_.end()) continue;
    if (std::any_of(shown_.begin(), shown_.end(), [&](const Shown& s) { return s.region == region; })) continue;
    if (static_cast<int>(shown_.size()) >= cfg_.max_photos) {
      const auto old = std::find_if(shown_.begin(), shown_.end(), [](const Shown& s) { return !s.pinned; });
      if (old == shown_.end()) continue;  // all pinned: no room
      out.events.push_back({frame.time_s, "photo hidden", old->region});
      shown_.erase(old);
    }
    shown_.push_back({region, false});
    out.events.push_back({frame.time_s, "photo shown", region});
  }

  ObjectLook look;
  look.object_id = relief_id_;
  look.texture = texture_;
  look.context = context_;
  look.context_size = cfg_.context_size;
  out.looks.push_back(look);
  for (size_t k = 0; k < shown_.size(); ++k) {
    const auto lm = std::find_if(landmarks_.begin(), landmarks_.end(), [&](const Landmark& l) { return l.region == shown_[k].region; });
    AppElement e;
    e.id = "photo:" + lm->region;
    e.size = cfg_.photo_size;
    e.object_id = relief_id_;
    e.anchor = lm->anchor;
    e.image = lm->photo;
    e.pinned = shown_[k].pinned;
    e.priority = static_cast<int>(k);  // newer photos first: the one just asked for gets the best place
    out.elements.push_back(e);
  }
  return out;
}

std::vector<Landmark> relief_landmarks(const TriangleMesh& mesh, const touch::RegionSet& regions) {
  static const std::map<std::string, std::pair<std::string, int>> known = {
      {"peak", {"The summit", 0}}, {"second_peak", {"North peak", 1}}, {"east_hill", {"East hill", 2}}, {"west_hill", {"West hill", 3}}};
  std::vector<Landmark> out;
  int n = 0;
  for (const auto& r : regions.regions) {
    Landmark l;
    l.region = r.name;
    const auto it = known.find(r.name);
    l.title = it != known.end() ? it->second.first : r.name;
    float best = -1;
    for (const auto& v : mesh.vertices)
      if (r.contains(v, -1, -1) && v.z() > best) {
        best = v.z();
        l.anchor = v;
      }
    if (best < 0) throw InputError("regions '" + r.name + "'", "no vertex of the model lies in the region's boxes or spheres");
    l.photo = photo(l.title, it != known.end() ? it->second.second : n);
    out.push_back(l);
    ++n;
  }
  return out;
}

}  // namespace flowput::apps
