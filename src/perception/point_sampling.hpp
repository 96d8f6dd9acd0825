#pragma once
// Thinning a point list: voxel-grid centroids and an even stride. Shared by recognition,
// the 6-DoF resting-pose search and the scanner, which each had a copy.
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace flowput::perception {

// Integer cell coordinates packed into one key (21 bits each: ±1 M cells, ±4 km at 4 mm).
inline std::uint64_t cell_key(int x, int y, int z = 0) {
  constexpr std::int64_t kOffset = 1 << 20;
  const auto u = [](int v) { return static_cast<std::uint64_t>(v + kOffset) & 0x1fffff; };
  return u(x) | (u(y) << 21) | (u(z) << 42);
}

// The cell of a coordinate for cells of size `cell` (metres).
inline int cell_of(float v, float cell) { return static_cast<int>(std::floor(v / cell)); }

// The centroid of the points in each `voxel`-sized cube (metres), sorted by position (x, then y,
// then z), so that the result does not depend on the cell keys' order. Each cell's points are
// summed in input order.
std::vector<Eigen::Vector3f> voxel_downsample(const std::vector<Eigen::Vector3f>& points, float voxel);

// At most n points, evenly strided (every points.size() / n-th); all of them when n <= 0 or
// there are no more than n. On a list sorted by position this thins it evenly in space.
std::vector<Eigen::Vector3f> thin(const std::vector<Eigen::Vector3f>& points, int n);

}  // namespace flowput::perception
