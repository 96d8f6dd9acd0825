#pragma once
// A model from an OFF file (Object File Format: "OFF", then "V F E" counts, V lines "x y z", F
// lines "n i0 i1 ... in-1" of convex polygons) for perception, in metres from `unit`.
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "io/mesh_io.hpp"
#include "perception/object_model.hpp"

namespace example {
using namespace flowput;

inline TriangleMesh read_off(const std::string& path, LengthUnit unit = LengthUnit::m) {
  std::ifstream in(path);
  if (!in) throw InputError(path, "cannot open the file");
  std::string magic;
  long v = -1, f = -1, e = -1;
  if (!(in >> magic >> v >> f >> e) || magic != "OFF" || v < 3 || f < 1)
    throw InputError(path, "not an OFF file (expected 'OFF' and the vertex, face and edge counts)");
  TriangleMesh mesh;
  const auto s = static_cast<float>(metres_per_unit(unit));
  for (long i = 0; i < v; ++i) {
    Eigen::Vector3f p;
    if (!(in >> p.x() >> p.y() >> p.z()) || !p.allFinite())
      throw InputError(path, "vertex " + std::to_string(i) + " of " + std::to_string(v) + " is missing or not a number");
    mesh.vertices.push_back(s * p);
  }
  for (long i = 0; i < f; ++i) {
    int n = 0;
    if (!(in >> n) || n < 3) throw InputError(path, "face " + std::to_string(i) + " has no corner count of 3 or more");
    std::vector<int> c(static_cast<size_t>(n));
    for (int& k : c)
      if (!(in >> k) || k < 0 || k >= v) throw InputError(path, "face " + std::to_string(i) + " has a corner that is no vertex");
    for (int k = 1; k + 1 < n; ++k) mesh.triangles.emplace_back(c[0], c[static_cast<size_t>(k)], c[static_cast<size_t>(k) + 1]);
  }
  mesh.name = std::filesystem::path(path).stem().string();
  return mesh;
}

// The model perception recognises and tracks (the same as for a PLY, STL or OBJ file).
inline perception::ObjectModel load_off_model(const std::string& name, const std::string& path, LengthUnit unit = LengthUnit::m) {
  return perception::ObjectModel(name, read_off(path, unit));
}

}  // namespace example
