#include "perception/preprocess.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace flowput::perception {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

constexpr float kInfinity = std::numeric_limits<float>::infinity();

struct Offset {
  int dx, dy, d2;  // d2 = dx² + dy² (pixels²)
};

// All offsets within a disk of `radius` pixels except (0, 0), nearest first: a neighbour count
// that stops at min_neighbours stops after a few of them on a surface.
std::vector<Offset> disk_offsets(int radius) {
  std::vector<Offset> out;
  for (int dy = -radius; dy <= radius; ++dy)
    for (int dx = -radius; dx <= radius; ++dx) {
      const int d2 = dx * dx + dy * dy;
      if (d2 > 0 && d2 <= radius * radius) out.push_back({dx, dy, d2});
    }
  std::stable_sort(out.begin(), out.end(), [](const Offset& a, const Offset& b) { return a.d2 < b.d2; });
  return out;
}

// The smallest angle between neighbouring pixel rays (z = 1 units, ≈ 1 / f), sampled over the
// image: projecting a metric radius with it over-estimates the window, never under-estimates.
float min_ray_spacing(const std::vector<Eigen::Vector3f>& rays, int w, int h) {
  float s = std::numeric_limits<float>::infinity();
  for (int y = 0; y + 1 < h; y += 8)
    for (int x = 0; x + 1 < w; x += 8) {
      const size_t i = static_cast<size_t>(y) * w + x;
      s = std::min({s, (rays[i + 1] - rays[i]).norm(), (rays[i + w] - rays[i]).norm()});
    }
  return std::isfinite(s) && s > 0 ? s : 1e-3f;
}

int window_radius(float metres, float z, float spacing, int cap) {
  return std::clamp(static_cast<int>(std::ceil(metres / (z * spacing))), 1, cap);
}


}  // namespace

PreprocessResult preprocess(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays, const Pose& T_table_camera,
                            const PreprocessConfig& cfg) {
  PreprocessScratch scratch;
  return preprocess(depth, rays, T_table_camera, cfg, scratch);
}

PreprocessResult preprocess(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays, const Pose& T_table_camera,
                            const PreprocessConfig& cfg, PreprocessScratch& scratch) {
  const int w = depth.width, h = depth.height;
  const size_t n = depth.size();
  if (rays.size() != n)
    throw std::invalid_argument("preprocess: " + std::to_string(rays.size()) + " rays for a " + std::to_string(w) + "×" +
                                std::to_string(h) + " depth image");
  PreprocessResult res;
  res.height = Image<float>(w, h, std::numeric_limits<float>::quiet_NaN());
  res.labels = Image<std::int32_t>(w, h, -1);
  if (n == 0) return res;
  const float* z_of = depth.data.data();
  auto point = [&](size_t i) -> Eigen::Vector3f { return z_of[i] * rays[i]; };  // camera frame

  // 1. Height above the table: the table frame's z row applied to z · ray (§4.1.2). Every later
  // step walks the list of pixels above the table, not the whole image: on a tabletop most pixels
  // are table.
  auto t0 = Clock::now();
  const Eigen::Vector3f up = T_table_camera.linear().row(2).transpose();
  const float up0 = T_table_camera.translation().z();
  std::vector<std::uint8_t>& above = scratch.above;
  above.assign(n, 0);
  std::vector<std::int32_t>& above_list = scratch.above_list;
  above_list.clear();
  float z_min = std::numeric_limits<float>::infinity();
  for (size_t i = 0; i < n; ++i) {
    const float z = z_of[i];
    if (!(z > 0.0f && z < kInfinity)) continue;  // no depth, or NaN
    const float ht = z * up.dot(rays[i]) + up0;
    res.height.data[i] = ht;
    if (ht > cfg.height_threshold) {
      above[i] = 1;
      above_list.push_back(static_cast<std::int32_t>(i));
      z_min = std::min(z_min, z);
    } else {
      ++res.table_pixels;
    }
  }
  res.time_ms_height = ms_since(t0);

  // 2. Isolated points (§4.1.2): min_neighbours others within neighbour_radius in 3D, looked for
  // in the image window that radius covers at this pixel's depth, nearest pixels first. Pixels
  // a window away from the border skip the bounds checks.
  t0 = Clock::now();
  const float spacing = min_ray_spacing(rays, w, h);
  const int max_r = std::isfinite(z_min) ? window_radius(cfg.neighbour_radius, z_min, spacing, cfg.max_window_px) : 1;
  std::vector<Offset> offsets = disk_offsets(max_r);
  std::vector<std::ptrdiff_t> linear(offsets.size());
  for (size_t k = 0; k < offsets.size(); ++k) linear[k] = static_cast<std::ptrdiff_t>(offsets[k].dy) * w + offsets[k].dx;
  const float r2 = cfg.neighbour_radius * cfg.neighbour_radius;
  std::vector<std::uint8_t>& kept = scratch.kept;
  kept.assign(n, 0);
  std::vector<std::int32_t>& kept_list = scratch.kept_list;
  kept_list.clear();
  for (const std::int32_t pi : above_list) {
    const size_t i = static_cast<size_t>(pi);
    const int x = pi % w, y = pi / w;
    const Eigen::Vector3f p = point(i);
    const int r = window_radius(cfg.neighbour_radius, z_of[i], spacing, max_r);
    const bool inside = x >= r && y >= r && x < w - r && y < h - r;
    int count = 0;
    for (size_t k = 0; k < offsets.size(); ++k) {
      const Offset& o = offsets[k];
      if (o.d2 > r * r) break;
      if (!inside) {
        const int xx = x + o.dx, yy = y + o.dy;
        if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
      }
      const size_t j = static_cast<size_t>(static_cast<std::ptrdiff_t>(i) + linear[k]);
      if (above[j] && (point(j) - p).squaredNorm() < r2 && ++count >= cfg.min_neighbours) break;
    }
    if (count >= cfg.min_neighbours) {
      kept[i] = 1;
      kept_list.push_back(pi);
    } else {
      ++res.removed_isolated;
    }
  }
  res.time_ms_filter = ms_since(t0);

  // 3. Clusters (§4.1.3). a) Components of 8-neighbouring pixels closer than connect_distance.
  // The disjoint sets are valid for kept pixels only (the others are never looked at).
  t0 = Clock::now();
  std::vector<std::int32_t>& parent = scratch.parent;
  parent.resize(n);
  for (const std::int32_t i : kept_list) parent[static_cast<size_t>(i)] = i;
  auto find = [&parent](std::int32_t a) {
    while (parent[static_cast<size_t>(a)] != a) a = parent[static_cast<size_t>(a)] = parent[static_cast<size_t>(parent[static_cast<size_t>(a)])];
    return a;
  };
  auto unite = [&](std::int32_t a, std::int32_t b) {
    a = find(a), b = find(b);
    if (a != b) parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);  // the smaller index is the root
  };
  const float c2 = cfg.connect_distance * cfg.connect_distance;
  for (const std::int32_t pi : kept_list) {
    const size_t i = static_cast<size_t>(pi);
    const int x = pi % w, y = pi / w;
    const Eigen::Vector3f p = point(i);
    auto link = [&](int xx, int yy) {
      if (xx < 0 || xx >= w || yy >= h) return;
      const size_t j = static_cast<size_t>(yy) * w + xx;
      if (kept[j] && (point(j) - p).squaredNorm() < c2) unite(pi, static_cast<std::int32_t>(j));
    };
    link(x + 1, y);
    link(x - 1, y + 1);
    link(x, y + 1);
    link(x + 1, y + 1);
  }

  // b) Components closer than cluster_tolerance are merged. Only components whose bounding
  // boxes, grown by the tolerance, overlap another's are searched, and only from their edge
  // pixels (a pixel with an 8-neighbour outside its component), in an image window of the
  // tolerance projected at the pixel's depth, sampled every third of its radius. The sampling
  // can miss a part thinner than that stride (≈ 0.7 cm at 95 cm); an approximation that keeps
  // this step under a millisecond.
  std::vector<std::int32_t>& root_of = scratch.root_of;  // valid where kept
  root_of.resize(n);
  std::vector<std::int32_t> roots;  // distinct component roots
  for (const std::int32_t i : kept_list) {
    root_of[static_cast<size_t>(i)] = find(i);
    if (root_of[static_cast<size_t>(i)] == i) roots.push_back(i);
  }
  auto root_at = [&](size_t j) { return kept[j] ? root_of[j] : -1; };
  if (cfg.cluster_tolerance > cfg.connect_distance && roots.size() > 1) {
    std::vector<std::int32_t>& comp_of_root = scratch.comp_of_root;  // root pixel → component number
    comp_of_root.resize(n);
    for (size_t k = 0; k < roots.size(); ++k) comp_of_root[static_cast<size_t>(roots[k])] = static_cast<std::int32_t>(k);
    std::vector<Aabb> box(roots.size());
    for (const std::int32_t i : kept_list)
      box[static_cast<size_t>(comp_of_root[static_cast<size_t>(root_of[static_cast<size_t>(i)])])].extend(point(static_cast<size_t>(i)));
    const Eigen::Vector3f grow = Eigen::Vector3f::Constant(cfg.cluster_tolerance);
    // For each component, the other components whose grown boxes overlap its box.
    std::vector<std::vector<std::int32_t>> near(roots.size());
    for (size_t a = 0; a < roots.size(); ++a)
      for (size_t b = a + 1; b < roots.size(); ++b)
        if (((box[a].min - grow).array() <= box[b].max.array()).all() && ((box[b].min - grow).array() <= box[a].max.array()).all()) {
          near[a].push_back(static_cast<std::int32_t>(b));
          near[b].push_back(static_cast<std::int32_t>(a));
        }
    const float t2 = cfg.cluster_tolerance * cfg.cluster_tolerance;
    for (const std::int32_t pi : kept_list) {
      const size_t i = static_cast<size_t>(pi);
      const std::int32_t root = root_of[i];
      const std::vector<std::int32_t>& others = near[static_cast<size_t>(comp_of_root[static_cast<size_t>(root)])];
      if (others.empty()) continue;
      // Only pixels within the tolerance of another component's box can be that close to it.
      const Eigen::Vector3f p = point(i);
      bool close = false;
      for (const std::int32_t b : others)
        close |= ((box[static_cast<size_t>(b)].min - grow).array() <= p.array()).all() &&
                 (p.array() <= (box[static_cast<size_t>(b)].max + grow).array()).all();
      if (!close) continue;
      const int x = pi % w, y = pi / w;
      bool edge = false;
      for (int dy = -1; dy <= 1 && !edge; ++dy)
        for (int dx = -1; dx <= 1 && !edge; ++dx) {
          const int xx = x + dx, yy = y + dy;
          edge = xx < 0 || yy < 0 || xx >= w || yy >= h || root_at(static_cast<size_t>(yy) * w + xx) != root;
        }
      if (!edge) continue;
      const int r = window_radius(cfg.cluster_tolerance, z_of[i], spacing, cfg.max_window_px);
      const int stride = std::max(1, r / 3);
      for (int dy = -r; dy <= r; dy += stride)
        for (int dx = -r; dx <= r; dx += stride) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
          const size_t j = static_cast<size_t>(yy) * w + xx;
          const std::int32_t other = root_at(j);
          if (other < 0 || other == root) continue;
          if ((point(j) - p).squaredNorm() < t2) unite(root, other);
        }
    }
  }

  // c) Number the clusters in image order (deterministic), drop the small ones.
  std::vector<std::int32_t>& size_of = scratch.size_of;  // valid at roots
  size_of.resize(n);
  std::vector<std::int32_t>& cluster_of_root = scratch.cluster_of_root;  // valid at roots
  cluster_of_root.resize(n);
  for (const std::int32_t i : kept_list) {
    const std::int32_t root = find(i);
    root_of[static_cast<size_t>(i)] = root;
    size_of[static_cast<size_t>(root)] = 0;
    cluster_of_root[static_cast<size_t>(root)] = -1;
  }
  for (const std::int32_t i : kept_list) ++size_of[static_cast<size_t>(root_of[static_cast<size_t>(i)])];
  res.above_pixels.reserve(kept_list.size());
  res.above_points_table.reserve(kept_list.size());
  const int m = cfg.border_margin_px;
  for (const std::int32_t pi : kept_list) {
    const size_t i = static_cast<size_t>(pi);
    const std::int32_t root = root_of[i];
    const Eigen::Vector3f p_table = T_table_camera * point(i);
    res.above_pixels.push_back(pi);
    res.above_points_table.push_back(p_table);
    if (size_of[static_cast<size_t>(root)] < cfg.min_cluster_points) {
      ++res.removed_small;
      continue;
    }
    std::int32_t& k = cluster_of_root[static_cast<size_t>(root)];
    if (k < 0) {
      k = static_cast<std::int32_t>(res.clusters.size());
      res.clusters.emplace_back();
      res.clusters.back().pixels.reserve(static_cast<size_t>(size_of[static_cast<size_t>(root)]));
      res.clusters.back().points_table.reserve(static_cast<size_t>(size_of[static_cast<size_t>(root)]));
    }
    Cluster& c = res.clusters[static_cast<size_t>(k)];
    c.pixels.push_back(pi);
    c.points_table.push_back(p_table);
    c.bounds_table.extend(p_table);
    const int x = pi % w, y = pi / w;
    if (x < m || y < m || x >= w - m || y >= h - m) c.touches_border = true;
    res.labels.data[i] = k;
  }
  res.time_ms_cluster = ms_since(t0);
  return res;
}

std::vector<Eigen::Vector3f> points_in_box(const std::vector<Eigen::Vector3f>& points_table, const Aabb& box_object,
                                           const Pose& T_table_object, float margin) {
  std::vector<Eigen::Vector3f> out;
  if (!box_object.valid()) return out;
  const Pose T_object_table = T_table_object.inverse();
  const Eigen::Vector3f lo = box_object.min.array() - margin, hi = box_object.max.array() + margin;
  for (const auto& p : points_table) {
    const Eigen::Vector3f q = T_object_table * p;
    if ((q.array() >= lo.array()).all() && (q.array() <= hi.array()).all()) out.push_back(p);
  }
  return out;
}

}  // namespace flowput::perception
