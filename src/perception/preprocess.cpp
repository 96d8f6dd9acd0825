#include "perception/preprocess.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <span>
#include <string>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace flowput::perception {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

constexpr float kInfinity = std::numeric_limits<float>::infinity();
// Padding after the per-pixel buffers: the SSE2 loads at the last pixels read up to 4 floats
// (points) or 16 bytes (the above mask) past them; the extra lanes are masked out.
constexpr size_t kPad = 4, kBytePad = 16;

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
  if (cfg.images) {
    res.height = Image<float>(w, h, std::numeric_limits<float>::quiet_NaN());
    res.labels = Image<std::int32_t>(w, h, -1);
  }
  if (n == 0) return res;
  const float* z_of = depth.data.data();

  // 1. Height above the table: the table frame's z row applied to z · ray (§4.1.2). One
  // branch-free pass over the image; every later step walks the list of pixels above the table,
  // not the whole image: on a tabletop most pixels are table. Those pixels get their table-frame
  // point once, here; the later steps only read it (distances are the same in either frame).
  auto t0 = Clock::now();
  const Eigen::Matrix3f R = T_table_camera.linear();
  const Eigen::Vector3f t = T_table_camera.translation();
  const float ux = R(2, 0), uy = R(2, 1), uz = R(2, 2), up0 = t.z();
  const float threshold = cfg.height_threshold;
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  std::vector<std::uint8_t>& above = scratch.above;
  above.resize(n + kBytePad);
  std::fill(above.begin() + static_cast<std::ptrdiff_t>(n), above.end(), std::uint8_t{0});  // loads past the last pixel read zeros
  std::vector<std::int32_t>& above_list = scratch.above_list;
  if (above_list.size() < n) above_list.resize(n);  // never shrunk: refilling it would cost a pass
  size_t n_above = 0;
  // up · ray per pixel depends only on the rays and the camera's pose, which a pipeline passes
  // unchanged every frame: it is kept in the scratch and recomputed when either changes (the
  // rays are compared with a copy, which costs less than the products). Same float expression,
  // same order as computing it in the pass, so the heights are the same bits.
  if (scratch.rays.size() != n || !(scratch.up == Eigen::Vector3f(ux, uy, uz)) ||
      std::memcmp(scratch.rays.data(), rays.data(), n * sizeof(Eigen::Vector3f)) != 0) {
    scratch.rays = rays;
    scratch.up = Eigen::Vector3f(ux, uy, uz);
    scratch.up_dot.resize(n);
    for (size_t i = 0; i < n; ++i) scratch.up_dot[i] = ux * rays[i].x() + uy * rays[i].y() + uz * rays[i].z();
  }
  {
    float* H = cfg.images ? res.height.data.data() : nullptr;
    std::uint8_t* A = above.data();
    std::int32_t* L = above_list.data();
    const float* D = scratch.up_dot.data();
    size_t count = 0;
    int table = 0;
    size_t i = 0;
#if defined(__SSE2__)
    // Four pixels at a time, the heights compared in lanes; the indices of the (few) pixels above
    // go to the list from a bit mask.
    const __m128 vup0 = _mm_set1_ps(up0);
    const __m128 vthr = _mm_set1_ps(threshold), vzero = _mm_setzero_ps(), vinf = _mm_set1_ps(kInfinity), vnan = _mm_set1_ps(kNaN);
    for (; i + 4 <= n; i += 4) {
      const __m128 z = _mm_loadu_ps(z_of + i);
      const __m128 ht = _mm_add_ps(_mm_mul_ps(z, _mm_loadu_ps(D + i)), vup0);
      const __m128 valid = _mm_and_ps(_mm_cmpgt_ps(z, vzero), _mm_cmplt_ps(z, vinf));  // NaN compares false
      const __m128 a = _mm_and_ps(valid, _mm_cmpgt_ps(ht, vthr));
      if (H) _mm_storeu_ps(H + i, _mm_or_ps(_mm_and_ps(valid, ht), _mm_andnot_ps(valid, vnan)));
      int mask = _mm_movemask_ps(a);
      // Bit counts and bytes from a table: without -mpopcnt __builtin_popcount is a library call.
      static constexpr std::uint8_t kBits[16] = {0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4};
      table += kBits[_mm_movemask_ps(valid)] - kBits[mask];
      static constexpr std::uint32_t kBytes[16] = {0x00000000, 0x00000001, 0x00000100, 0x00000101, 0x00010000, 0x00010001,
                                                   0x00010100, 0x00010101, 0x01000000, 0x01000001, 0x01000100, 0x01000101,
                                                   0x01010000, 0x01010001, 0x01010100, 0x01010101};
      std::memcpy(A + i, &kBytes[mask], 4);  // little-endian: byte k is bit k
      while (mask) {
        L[count++] = static_cast<std::int32_t>(i) + __builtin_ctz(static_cast<unsigned>(mask));
        mask &= mask - 1;
      }
    }
#endif
    for (; i < n; ++i) {
      const float z = z_of[i];
      const bool valid = z > 0.0f && z < kInfinity;  // false for no depth and NaN
      const float ht = z * D[i] + up0;
      const bool a = valid && ht > threshold;
      if (H) H[i] = valid ? ht : kNaN;
      A[i] = a;
      L[count] = static_cast<std::int32_t>(i);
      count += a;
      table += valid && !a;
    }
    n_above = count;
    res.table_pixels = table;
  }
  // Table-frame points of the pixels above the table, in three planes (x, y, z) so that the
  // filter below reads three neighbours of a row with one load each. Padded by kPad floats: the
  // fourth lane of a load at the last pixel of the image reads past it (and is masked out).
  std::vector<float>& X = scratch.point_x;
  std::vector<float>& Y = scratch.point_y;
  std::vector<float>& Z = scratch.point_z;
  X.resize(n + kPad), Y.resize(n + kPad), Z.resize(n + kPad);
  float z_min = kInfinity;
  for (const std::int32_t pi : std::span<const std::int32_t>(above_list.data(), n_above)) {
    const size_t i = static_cast<size_t>(pi);
    // R (z ray) + t written out, in the order Eigen's product sums (the same bits).
    const float z = z_of[i], px = z * rays[i].x(), py = z * rays[i].y(), pz = z * rays[i].z();
    X[i] = R(0, 0) * px + R(0, 1) * py + R(0, 2) * pz + t.x();
    Y[i] = R(1, 0) * px + R(1, 1) * py + R(1, 2) * pz + t.y();
    Z[i] = R(2, 0) * px + R(2, 1) * py + R(2, 2) * pz + t.z();
    z_min = std::min(z_min, z_of[i]);
  }
  res.time_ms_height = ms_since(t0);

  // 2. Isolated points (§4.1.2): min_neighbours others within neighbour_radius in 3D, looked for
  // in the image window that radius covers at this pixel's depth. Each pixel is settled by the
  // cheapest of three exact tests, in this order:
  //   a) its eight neighbours (all inside the disk once its radius is 2 pixels or more), the three
  //      of each row compared in one SSE2 step: on a surface that already finds min_neighbours;
  //   b) the count of pixels above the table in its square window (sums of bytes, one SSE2 step
  //      a row): fewer than min_neighbours others there and it cannot have them within the disk
  //      (the disk lies in the square and a neighbour must be above the table) — most of the
  //      table's noise above the threshold (≈ 5 % of the table, single pixels) goes here;
  //   c) the rest of the disk, nearest pixels first, stopping at min_neighbours.
  // Pixels near the border (or with a window over 7 pixels) skip a) or b) and walk the disk.
  //
  // 3a. Components, in the same pass: a pixel that is kept joins its kept left and three upper
  // 8-neighbours closer than connect_distance (those are settled already: the list is in image
  // order). The distances to them are the ones a) computed.
  t0 = Clock::now();
  const float spacing = min_ray_spacing(rays, w, h);
  const int max_r = std::isfinite(z_min) ? window_radius(cfg.neighbour_radius, z_min, spacing, cfg.max_window_px) : 1;
  const std::vector<Offset> offsets = disk_offsets(max_r);
  std::vector<std::ptrdiff_t> linear(offsets.size());
  for (size_t k = 0; k < offsets.size(); ++k) linear[k] = static_cast<std::ptrdiff_t>(offsets[k].dy) * w + offsets[k].dx;
  // offsets_within[r]: how many of the (sorted) offsets lie within radius r.
  std::vector<size_t> offsets_within(static_cast<size_t>(max_r) + 1, 0);
  for (int r = 0; r <= max_r; ++r)
    offsets_within[static_cast<size_t>(r)] = static_cast<size_t>(
        std::partition_point(offsets.begin(), offsets.end(), [r](const Offset& o) { return o.d2 <= r * r; }) - offsets.begin());
  const float r2 = cfg.neighbour_radius * cfg.neighbour_radius;
  const float c2 = cfg.connect_distance * cfg.connect_distance;
  // 1 / (z · spacing) turns metres into pixels at depth z; the radius in pixels is the same
  // ceil(radius / (z · spacing)) window_radius() computes.
  const float radius_over_spacing = cfg.neighbour_radius / spacing;
  // A kept pixel is marked 2 in `above` (still non-zero for the neighbour counts of this step).
  std::vector<std::int32_t>& kept_list = scratch.kept_list;
  kept_list.clear();
  const std::uint8_t* K = above.data();  // K[j] == 2: kept
  const float* Xp = X.data();
  const float* Yp = Y.data();
  const float* Zp = Z.data();
  // Squared distance between the points of pixels i and j, in plain floats (the hot loops). The
  // SSE2 lanes below compute the same expression in the same order, so both agree exactly.
  auto dist2 = [Xp, Yp, Zp](size_t i, size_t j) {
    const float dx = Xp[j] - Xp[i], dy = Yp[j] - Yp[i], dz = Zp[j] - Zp[i];
    return dx * dx + dy * dy + dz * dz;
  };
  const int min_nb = cfg.min_neighbours;
  const std::ptrdiff_t* lin = linear.data();
  std::vector<std::int32_t>& parent = scratch.parent;  // disjoint sets, valid for kept pixels only
  parent.resize(n);
  std::int32_t* par = parent.data();
  auto find = [par](std::int32_t a) {
    while (par[a] != a) a = par[a] = par[par[a]];
    return a;
  };
  auto unite = [&](std::int32_t a, std::int32_t b) {
    if (par[a] == par[b]) return;  // most neighbours already share a parent
    a = find(a), b = find(b);
    if (a != b) par[std::max(a, b)] = std::min(a, b);  // the smaller index is the root
  };
  // Bit counts from a table: without -mpopcnt __builtin_popcount is a library call.
  static constexpr std::uint8_t kBits[8] = {0, 1, 1, 2, 1, 2, 2, 3};
#if defined(__SSE2__)
  const __m128 vr2 = _mm_set1_ps(r2), vc2 = _mm_set1_ps(c2);
  const __m128i vzero_i = _mm_setzero_si128(), vone_i = _mm_set1_epi8(1);
  // kFirstBytes + 16 - len: a mask of the first len bytes of 16.
  alignas(16) static constexpr std::uint8_t kFirstBytes[32] = {255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255,
                                                               0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0};
  // Bits 0–2: which of the bytes at p[0..2] are non-zero (above the table) and which are 2 (kept).
  auto above_bits = [vzero_i](const std::uint8_t* p) {
    std::uint32_t u;
    std::memcpy(&u, p, 4);
    return ~_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_cvtsi32_si128(static_cast<int>(u)), vzero_i)) & 7;
  };
  const __m128i vtwo_i = _mm_set1_epi8(2);
  auto kept_bits = [vtwo_i](const std::uint8_t* p) {
    std::uint32_t u;
    std::memcpy(&u, p, 4);
    return _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_cvtsi32_si128(static_cast<int>(u)), vtwo_i)) & 7;
  };
#endif
  for (const std::int32_t pi : std::span<const std::int32_t>(above_list.data(), n_above)) {
    const size_t i = static_cast<size_t>(pi);
    const int x = pi % w, y = pi / w;
    const float rf = radius_over_spacing / z_of[i];
    int r = static_cast<int>(rf);  // ceil(rf) for rf ≥ 0, without a library call
    r = std::clamp(r + (static_cast<float>(r) < rf), 1, max_r);
    const bool inside = x >= r && y >= r && x < w - r && y < h - r;
    int count = 0;
    size_t k = 0;  // the next offset of the disk to look at
    bool kept = false;
    int near_up = 0, near_left = 0;  // bits: the upper three / left neighbours closer than connect_distance
    bool have_near = false;
#if defined(__SSE2__)
    if (r >= 2 && inside) {
      // a) The 3 × 3 neighbourhood (rows y − 1, y, y + 1; lanes x − 1 … x + 2, the last unused).
      const __m128 cx = _mm_set1_ps(Xp[i]), cy = _mm_set1_ps(Yp[i]), cz = _mm_set1_ps(Zp[i]);
      auto row_d2 = [&](size_t j) {
        const __m128 dx = _mm_sub_ps(_mm_loadu_ps(Xp + j), cx), dy = _mm_sub_ps(_mm_loadu_ps(Yp + j), cy), dz = _mm_sub_ps(_mm_loadu_ps(Zp + j), cz);
        return _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
      };
      const size_t up = i - static_cast<size_t>(w) - 1, mid = i - 1, down = i + static_cast<size_t>(w) - 1;
      const __m128 d_up = row_d2(up), d_mid = row_d2(mid), d_down = row_d2(down);
      const int in_up = _mm_movemask_ps(_mm_cmplt_ps(d_up, vr2)) & above_bits(K + up);
      const int in_mid = _mm_movemask_ps(_mm_cmplt_ps(d_mid, vr2)) & above_bits(K + mid) & 5;
      const int in_down = _mm_movemask_ps(_mm_cmplt_ps(d_down, vr2)) & above_bits(K + down);
      count = kBits[in_up] + kBits[in_mid] + kBits[in_down];
      k = 8;  // the first eight offsets (d² = 1 and 2) are these neighbours
      near_up = _mm_movemask_ps(_mm_cmplt_ps(d_up, vc2)) & kept_bits(K + up);
      near_left = _mm_movemask_ps(_mm_cmplt_ps(d_mid, vc2)) & kept_bits(K + mid) & 1;
      have_near = true;
      kept = count >= min_nb;
      if (!kept && r <= 7) {
        // b) Pixels above the table in the square window, one row of bytes (0, 1 or 2) at a time.
        const __m128i first = _mm_loadu_si128(reinterpret_cast<const __m128i*>(kFirstBytes + 16 - (2 * r + 1)));
        __m128i sum = _mm_setzero_si128();
        const std::uint8_t* row = K + (static_cast<size_t>(y - r) * w + static_cast<size_t>(x - r));
        for (int dy = -r; dy <= r; ++dy, row += w) {
          const __m128i b = _mm_and_si128(_mm_min_epu8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(row)), vone_i), first);
          sum = _mm_add_epi64(sum, _mm_sad_epu8(b, vzero_i));
        }
        const int in_square = _mm_cvtsi128_si32(sum) + _mm_cvtsi128_si32(_mm_srli_si128(sum, 8));
        if (in_square - 1 < min_nb) k = offsets_within[static_cast<size_t>(r)];  // settled: too few
      }
    }
#endif
    if (!kept) {
      // c) The rest of the disk.
      const size_t end = offsets_within[static_cast<size_t>(r)];
      if (inside) {
        for (; k < end && count < min_nb; ++k) {
          const size_t j = static_cast<size_t>(pi + lin[k]);
          count += K[j] && dist2(i, j) < r2;
        }
      } else {
        for (; k < end && count < min_nb; ++k) {
          const int xx = x + offsets[k].dx, yy = y + offsets[k].dy;
          if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
          const size_t j = static_cast<size_t>(pi + lin[k]);
          count += K[j] && dist2(i, j) < r2;
        }
      }
      kept = count >= min_nb;
    }
    if (!kept) {
      ++res.removed_isolated;
      continue;
    }
    above[i] = 2;
    kept_list.push_back(pi);
    par[i] = pi;
    // 3a. Join the kept upper and left neighbours closer than connect_distance. The pixel is a
    // set of its own until its first link, which therefore just hangs it under that neighbour's
    // root (smaller than pi: the smaller index stays the root).
    if (have_near) {
      const int links = near_up | near_left << 3;  // bits 0–2: up-left, up, up-right; 3: left
      if (links) {
        static constexpr std::int8_t kLowest[16] = {-1, 0, 1, 0, 2, 0, 1, 0, 3, 0, 1, 0, 2, 0, 1, 0};
        auto neighbour = [&](int b) { return b < 3 ? pi - w - 1 + b : pi - 1; };
        const int first = kLowest[links];
        par[i] = find(neighbour(first));
        for (int b = first + 1; b < 4; ++b)
          if (links >> b & 1) unite(pi, neighbour(b));
      }
    } else {
      if (x > 0 && K[i - 1] == 2 && dist2(i, i - 1) < c2) unite(pi, pi - 1);
      if (y > 0) {
        const size_t u = i - static_cast<size_t>(w);
        if (x > 0 && K[u - 1] == 2 && dist2(i, u - 1) < c2) unite(pi, static_cast<std::int32_t>(u - 1));
        if (K[u] == 2 && dist2(i, u) < c2) unite(pi, static_cast<std::int32_t>(u));
        if (x + 1 < w && K[u + 1] == 2 && dist2(i, u + 1) < c2) unite(pi, static_cast<std::int32_t>(u + 1));
      }
    }
  }
  res.time_ms_filter = ms_since(t0);

  // 3. Clusters (§4.1.3): the components of 3a, merged and numbered.
  t0 = Clock::now();
  auto point = [Xp, Yp, Zp](size_t i) { return Eigen::Vector3f(Xp[i], Yp[i], Zp[i]); };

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
  auto root_at = [&](size_t j) { return K[j] == 2 ? root_of[j] : -1; };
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
    std::vector<Aabb> grown(roots.size());
    for (size_t a = 0; a < roots.size(); ++a) grown[a].min = box[a].min - grow, grown[a].max = box[a].max + grow;
    const float t2 = cfg.cluster_tolerance * cfg.cluster_tolerance;
    for (const std::int32_t pi : kept_list) {
      const size_t i = static_cast<size_t>(pi);
      const std::int32_t root = root_of[i];
      const std::vector<std::int32_t>& others = near[static_cast<size_t>(comp_of_root[static_cast<size_t>(root)])];
      if (others.empty()) continue;
      // Only pixels within the tolerance of another component's box can be that close to it, and
      // only components not merged with this one yet need looking for (a pixel within the
      // tolerance of component C lies in C's grown box, so C is among `others`: skipping the
      // pixel when every one of them is merged already changes no union's outcome).
      const Eigen::Vector3f p = point(i);
      bool close = false;
      for (const std::int32_t b : others) {
        const Aabb& g = grown[static_cast<size_t>(b)];
        if ((g.min.array() <= p.array()).all() && (p.array() <= g.max.array()).all() && find(roots[static_cast<size_t>(b)]) != find(root)) {
          close = true;
          break;
        }
      }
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
  // A set's root is its smallest pixel (unite keeps the smaller index), which the list (in image
  // order) reaches first: one pass resets and counts.
  for (const std::int32_t i : kept_list) {
    const std::int32_t root = find(i);
    root_of[static_cast<size_t>(i)] = root;
    if (root == i) {
      size_of[static_cast<size_t>(root)] = 0;
      cluster_of_root[static_cast<size_t>(root)] = -1;
    }
    ++size_of[static_cast<size_t>(root)];
  }
  res.above_pixels.assign(kept_list.begin(), kept_list.end());
  res.above_points_table.resize(kept_list.size());
  res.above_cluster.assign(kept_list.size(), -1);
  const int m = cfg.border_margin_px;
  for (size_t q = 0; q < kept_list.size(); ++q) {
    const std::int32_t pi = kept_list[q];
    const size_t i = static_cast<size_t>(pi);
    const std::int32_t root = root_of[i];
    const Eigen::Vector3f p_table = point(i);
    res.above_points_table[q] = p_table;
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
    res.above_cluster[q] = k;
    if (cfg.images) res.labels.data[i] = k;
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
  // The table-frame bounds of the (rotated) box: a point outside them is outside the box, and
  // most of a frame's points are, so three comparisons settle them without the transform.
  Aabb outer;
  for (int c = 0; c < 8; ++c)
    outer.extend(T_table_object * Eigen::Vector3f(c & 1 ? hi.x() : lo.x(), c & 2 ? hi.y() : lo.y(), c & 4 ? hi.z() : lo.z()));
  const float x0 = outer.min.x(), x1 = outer.max.x(), y0 = outer.min.y(), y1 = outer.max.y(), z0 = outer.min.z(), z1 = outer.max.z();
  for (const auto& p : points_table) {
    if (p.x() < x0 || p.x() > x1 || p.y() < y0 || p.y() > y1 || p.z() < z0 || p.z() > z1) continue;
    const Eigen::Vector3f q = T_object_table * p;
    if ((q.array() >= lo.array()).all() && (q.array() <= hi.array()).all()) out.push_back(p);
  }
  return out;
}

}  // namespace flowput::perception
