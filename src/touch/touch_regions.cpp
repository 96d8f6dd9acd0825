#include "touch/touch_regions.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <set>

#include "core/error.hpp"

namespace flowput::touch {

bool TouchRegion::contains(const Eigen::Vector3f& p, int sample, int triangle) const {
  if (sample >= 0 && std::find(samples.begin(), samples.end(), sample) != samples.end()) return true;
  if (triangle >= 0 && std::find(triangles.begin(), triangles.end(), triangle) != triangles.end()) return true;
  for (const Aabb& b : boxes)
    if ((p.array() >= b.min.array()).all() && (p.array() <= b.max.array()).all()) return true;
  for (const RegionSphere& s : spheres)
    if ((p - s.center).norm() <= s.radius) return true;
  return false;
}

std::string RegionSet::region_at(const Eigen::Vector3f& p, int sample, int triangle) const {
  for (const TouchRegion& r : regions)
    if (r.contains(p, sample, triangle)) return r.name;
  return {};
}

namespace {

using nlohmann::json;

void only_keys(const json& j, const std::set<std::string>& known, const std::string& where) {
  if (!j.is_object()) throw InputError(where, "expected an object");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!known.count(it.key())) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw InputError(where, "unknown key '" + it.key() + "' (known here: " + list + ")");
    }
}

Eigen::Vector3f vec3(const json& j, float scale, const std::string& where) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
    throw InputError(where, "expected three numbers");
  return Eigen::Vector3f(j[0].get<float>(), j[1].get<float>(), j[2].get<float>()) * scale;
}

std::vector<int> indices(const json& j, const std::string& where) {
  if (!j.is_array()) throw InputError(where, "expected a list of indices");
  std::vector<int> out;
  for (size_t i = 0; i < j.size(); ++i) {
    if (!j[i].is_number_integer() || j[i].get<long long>() < 0)
      throw InputError(where + "[" + std::to_string(i) + "]", "expected a non-negative integer");
    out.push_back(j[i].get<int>());
  }
  return out;
}

}  // namespace

RegionSet parse_regions(const std::string& text, const std::string& where) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number beyond double
    throw InputError(where, std::string("not valid JSON: ") + e.what());
  }
  only_keys(j, {"format_version", "model", "unit", "regions"}, where);
  if (j.contains("format_version") && (!j["format_version"].is_number_integer() || j["format_version"].get<int>() != 1))
    throw InputError(where + ": format_version", "only version 1 is known");
  RegionSet set;
  if (j.contains("model")) {
    if (!j["model"].is_string()) throw InputError(where + ": model", "expected a string");
    set.model = j["model"].get<std::string>();
  }
  float scale = 1;
  if (j.contains("unit")) {
    const std::string u = j["unit"].is_string() ? j["unit"].get<std::string>() : "";
    if (u == "m") scale = 1;
    else if (u == "cm") scale = 0.01f;
    else if (u == "mm") scale = 0.001f;
    else throw InputError(where + ": unit", "expected m, cm or mm");
  }
  if (!j.contains("regions") || !j["regions"].is_array()) throw InputError(where + ": regions", "expected a list of regions");
  for (size_t i = 0; i < j["regions"].size(); ++i) {
    const json& r = j["regions"][i];
    const std::string w = where + ": regions[" + std::to_string(i) + "]";
    only_keys(r, {"name", "triangles", "samples", "boxes", "spheres"}, w);
    TouchRegion reg;
    if (!r.contains("name") || !r["name"].is_string() || r["name"].get<std::string>().empty()) throw InputError(w + ".name", "a region needs a name");
    reg.name = r["name"].get<std::string>();
    if (r.contains("triangles")) reg.triangles = indices(r["triangles"], w + ".triangles");
    if (r.contains("samples")) reg.samples = indices(r["samples"], w + ".samples");
    if (r.contains("boxes")) {
      if (!r["boxes"].is_array()) throw InputError(w + ".boxes", "expected a list");
      for (size_t b = 0; b < r["boxes"].size(); ++b) {
        const std::string wb = w + ".boxes[" + std::to_string(b) + "]";
        only_keys(r["boxes"][b], {"min", "max"}, wb);
        if (!r["boxes"][b].contains("min") || !r["boxes"][b].contains("max")) throw InputError(wb, "a box needs min and max");
        Aabb box;
        box.min = vec3(r["boxes"][b]["min"], scale, wb + ".min");
        box.max = vec3(r["boxes"][b]["max"], scale, wb + ".max");
        if (!box.valid()) throw InputError(wb, "min must not exceed max");
        reg.boxes.push_back(box);
      }
    }
    if (r.contains("spheres")) {
      if (!r["spheres"].is_array()) throw InputError(w + ".spheres", "expected a list");
      for (size_t s = 0; s < r["spheres"].size(); ++s) {
        const std::string ws = w + ".spheres[" + std::to_string(s) + "]";
        only_keys(r["spheres"][s], {"center", "radius"}, ws);
        if (!r["spheres"][s].contains("center") || !r["spheres"][s].contains("radius")) throw InputError(ws, "a sphere needs center and radius");
        RegionSphere sp;
        sp.center = vec3(r["spheres"][s]["center"], scale, ws + ".center");
        if (!r["spheres"][s]["radius"].is_number() || !(r["spheres"][s]["radius"].get<float>() > 0))
          throw InputError(ws + ".radius", "expected a positive number");
        sp.radius = r["spheres"][s]["radius"].get<float>() * scale;
        reg.spheres.push_back(sp);
      }
    }
    if (reg.triangles.empty() && reg.samples.empty() && reg.boxes.empty() && reg.spheres.empty())
      throw InputError(w, "region '" + reg.name + "' names no triangles, samples, boxes or spheres");
    set.regions.push_back(std::move(reg));
  }
  return set;
}

std::string regions_to_json(const RegionSet& set) {
  json j;
  j["format_version"] = 1;
  j["model"] = set.model;
  j["unit"] = "m";
  j["regions"] = json::array();
  auto v = [](const Eigen::Vector3f& p) { return json::array({p.x(), p.y(), p.z()}); };
  for (const TouchRegion& r : set.regions) {
    json jr;
    jr["name"] = r.name;
    if (!r.triangles.empty()) jr["triangles"] = r.triangles;
    if (!r.samples.empty()) jr["samples"] = r.samples;
    if (!r.boxes.empty()) {
      jr["boxes"] = json::array();
      for (const Aabb& b : r.boxes) jr["boxes"].push_back({{"min", v(b.min)}, {"max", v(b.max)}});
    }
    if (!r.spheres.empty()) {
      jr["spheres"] = json::array();
      for (const RegionSphere& s : r.spheres) jr["spheres"].push_back({{"center", v(s.center)}, {"radius", s.radius}});
    }
    j["regions"].push_back(jr);
  }
  return j.dump(2) + "\n";
}

void check_regions(const RegionSet& set, size_t triangles, size_t samples, const std::string& where) {
  auto check = [&](const std::vector<int>& ids, size_t count, const std::string& key, const char* what) {
    for (size_t j = 0; j < ids.size(); ++j)
      if (ids[j] < 0 || static_cast<size_t>(ids[j]) >= count)
        throw InputError(key + "[" + std::to_string(j) + "]", std::string(what) + " " + std::to_string(ids[j]) + " does not exist (the model has " +
                                                                 std::to_string(count) + " " + what + "s)");
  };
  for (size_t i = 0; i < set.regions.size(); ++i) {
    const std::string w = where + ": regions[" + std::to_string(i) + "]";
    check(set.regions[i].triangles, triangles, w + ".triangles", "triangle");
    check(set.regions[i].samples, samples, w + ".samples", "sample");
  }
}

void RegionStore::load(const std::string& model, const std::string& json_text, const std::string& where, size_t triangles, size_t samples) {
  RegionSet set = parse_regions(json_text, where);
  check_regions(set, triangles, samples, where);
  for (auto& [name, s] : sets_)
    if (name == model) {
      s = std::move(set);
      return;
    }
  sets_.emplace_back(model, std::move(set));
}

const RegionSet& RegionStore::of(const std::string& model) const {
  static const RegionSet none;
  for (const auto& [name, s] : sets_)
    if (name == model) return s;
  return none;
}

}  // namespace flowput::touch
