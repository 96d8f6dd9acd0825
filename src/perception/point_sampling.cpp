#include "perception/point_sampling.hpp"

#include <algorithm>
#include <utility>

namespace flowput::perception {

// Sorted by cell instead of hashed (no allocation per cell): a stable sort keeps each cell's
// points in input order, so the sums, and the centroids, are the same floats a hash map's
// accumulation gives.
std::vector<Eigen::Vector3f> voxel_downsample(const std::vector<Eigen::Vector3f>& points, float voxel) {
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    keyed[i] = {cell_key(cell_of(p.x(), voxel), cell_of(p.y(), voxel), cell_of(p.z(), voxel)), static_cast<std::uint32_t>(i)};
  }
  std::stable_sort(keyed.begin(), keyed.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Eigen::Vector3f> out;
  for (size_t i = 0; i < keyed.size();) {
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    int n = 0;
    size_t j = i;
    for (; j < keyed.size() && keyed[j].first == keyed[i].first; ++j, ++n) sum += points[keyed[j].second];
    out.push_back(sum / static_cast<float>(n));
    i = j;
  }
  std::sort(out.begin(), out.end(), [](const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    return a.x() != b.x() ? a.x() < b.x() : a.y() != b.y() ? a.y() < b.y() : a.z() < b.z();
  });
  return out;
}

std::vector<Eigen::Vector3f> thin(const std::vector<Eigen::Vector3f>& points, int n) {
  if (n <= 0 || points.size() <= static_cast<size_t>(n)) return points;
  std::vector<Eigen::Vector3f> out;
  out.reserve(static_cast<size_t>(n));
  const double step = static_cast<double>(points.size()) / n;
  for (int i = 0; i < n; ++i) out.push_back(points[static_cast<size_t>(i * step)]);
  return out;
}

}  // namespace flowput::perception
