#pragma once
// Point-cloud PLY files (a `vertex` element with x y z and optionally nx ny nz, no faces needed)
// → PointSet, in metres. Scans and depth-camera captures are often stored this way; mesh files
// go through mesh_io.hpp instead, PCD files through pcd_io.hpp (target io_pcd).
//
// Formats: ascii, binary_little_endian, binary_big_endian; any scalar type for the properties.
// Errors: InputError whose where() is the path (missing file, malformed header or body, no x/y/z,
// no finite point). Thread safety: no state; concurrent calls on different files are safe.
#include <cstddef>
#include <string>

#include "core/point_set.hpp"
#include "io/mesh_io.hpp"

namespace flowput {

struct PlyCloud {
  PointSet points;         // unorganised; normals when the file has nx ny nz (normalised here)
  std::size_t faces = 0;   // faces the file declares (0: a pure point cloud)
};

PlyCloud load_ply_cloud(const std::string& path, LengthUnit unit = LengthUnit::m);

// Writes a binary little-endian point-cloud PLY: float x y z in `unit` (the set is in metres),
// float nx ny nz when it has normals, no faces; load_ply_cloud(path, unit) reads it back (exactly,
// for unit m). A scan (flowput scan) is stored this way. Throws InputError (where() = path) when
// the file cannot be written, std::invalid_argument for an empty set or normals of the wrong size.
void save_ply_cloud(const std::string& path, const PointSet& cloud, LengthUnit unit = LengthUnit::m);

}  // namespace flowput
