#pragma once
// Touch regions (§4.4): named parts of a model (a car's roof, its tires) that act as buttons. A
// touch whose closest surface point lies in a region carries the region's name; regions with the
// same name on different models mean the same thing (§6.2: every car has tires).
//
// A region is any union of
//  - triangles of the model's mesh (indices),
//  - samples of the model's 2 mm tracking cloud (indices; the cloud is deterministic for a mesh),
//  - boxes (min, max) and spheres (centre, radius) in model coordinates.
// A surface point is in a region when its nearest sample, or that sample's triangle, is listed, or
// the point lies in one of its volumes. The first matching region in file order wins.
//
// Region file (JSON, beside the model, e.g. car.regions.json; format_version 1):
//   {"format_version": 1, "model": "toy_car", "unit": "m",
//    "regions": [{"name": "roof", "boxes": [{"min": [x, y, z], "max": [x, y, z]}]},
//                {"name": "tire", "spheres": [{"center": [x, y, z], "radius": r}], "triangles": [..], "samples": [..]}]}
// `unit` (m, cm, mm) applies to box and sphere coordinates. Parsing takes the text (no file
// access here): InputError naming `where` and the key for anything malformed or unknown.
#include <string>
#include <vector>

#include "core/mesh.hpp"

namespace flowput::touch {

struct RegionSphere {
  Eigen::Vector3f center = Eigen::Vector3f::Zero();  // metres, model frame
  float radius = 0;                                 // metres
};

struct TouchRegion {
  std::string name;
  std::vector<int> triangles, samples;
  std::vector<Aabb> boxes;  // metres, model frame
  std::vector<RegionSphere> spheres;
  bool contains(const Eigen::Vector3f& p_object, int sample, int triangle) const;
};

struct RegionSet {
  std::string model;  // the model name the file was made for (informational)
  std::vector<TouchRegion> regions;
  // The first region containing the point, or "" (see the file comment).
  std::string region_at(const Eigen::Vector3f& p_object, int sample = -1, int triangle = -1) const;
};

// Throws InputError(where + key, ...) for malformed JSON, unknown keys, a missing name, an empty
// region, negative indices, a box with min > max, a sphere with radius <= 0, an unknown unit.
RegionSet parse_regions(const std::string& json_text, const std::string& where);
// Metres in the file (unit "m"), format_version 1, pretty-printed.
std::string regions_to_json(const RegionSet& set);

// Checks a parsed set against the model it is for: every triangle index below `triangles` (the
// mesh's), every sample index below `samples` (its 2 mm tracking cloud's). Throws
// InputError(where + ": regions[i].triangles[j]" or ".samples[j]", ...) naming the index and
// how many the model has.
void check_regions(const RegionSet& set, size_t triangles, size_t samples, const std::string& where);

// The regions of the models in use, replaced only by a set that parses and checks: a bad file
// is refused (InputError from parse_regions / check_regions) and the previous regions stay.
class RegionStore {
 public:
  // Parses `json_text` (from `where`, e.g. the file's name) and checks it against the model's
  // triangle and sample counts; on success it replaces the model's regions. Throws InputError
  // and changes nothing otherwise.
  void load(const std::string& model, const std::string& json_text, const std::string& where, size_t triangles, size_t samples);
  // The model's regions; an empty set for a model without any.
  const RegionSet& of(const std::string& model) const;

 private:
  std::vector<std::pair<std::string, RegionSet>> sets_;
};

}  // namespace flowput::touch
