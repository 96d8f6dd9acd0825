#include "perception/preprocess.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <span>
#include <string>

#include "perception/preprocess_kernels.hpp"

namespace flowput::perception {
namespace {

using kernels::DiskRows;
#if defined(__SSE2__)
using kernels::disk_count_sse2;
#endif
#if FLOWPUT_HEIGHTS_AVX2
using kernels::disk_count_avx2;
#endif

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

constexpr float kInfinity = std::numeric_limits<float>::infinity();
// Padding past a row (or past the end of the ray planes): SSE2 loads read up to 16 bytes or 4
// floats beyond the last pixel they need.
constexpr size_t kPad = 16;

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


// What one preprocess call's stages share: its inputs, the result being filled, and what each
// stage leaves for the next (the pixels above the table with their table-frame points in the
// scratch, then the kept pixels and their disjoint sets).
struct Frame {
  const DepthImage& depth;
  const std::vector<Eigen::Vector3f>& rays;
  const Pose& T_table_camera;
  const PreprocessConfig& cfg;
  PreprocessScratch& scratch;
  std::span<const float> table_height;  // per pixel (table_model.hpp), empty: the plane
  PreprocessResult& res;
  int w = 0, h = 0;
  size_t n = 0;
  const float* z_of = nullptr;
  size_t pad = 0;           // elements after the per-pixel buffers (a row and kPad)
  size_t n_above = 0;       // pixels above the table: the prefix of scratch.above_list
  float z_min = kInfinity;  // metres: the smallest depth of a pixel above the table
  float spacing = 0;        // min_ray_spacing of the rays
  size_t n_kept = 0;        // pixels the isolated-point filter kept: the prefix of scratch.kept_list
};

// Disjoint sets over pixels (scratch.parent): the root of a set is its smallest pixel.
FLOWPUT_INLINE inline std::int32_t find_root(std::int32_t* par, std::int32_t a) {
  while (par[a] != a) a = par[a] = par[par[a]];
  return a;
}
FLOWPUT_INLINE inline void unite_sets(std::int32_t* par, std::int32_t a, std::int32_t b) {
  if (par[a] == par[b]) return;  // most neighbours already share a parent
  a = find_root(par, a), b = find_root(par, b);
  if (a != b) par[std::max(a, b)] = std::min(a, b);  // the smaller index is the root
}

// 1. Height above the table: the table frame's z row applied to z · ray (§4.1.2), less the
// table model's height per pixel when there is one. One branch-free pass over the image
// (kernels::heights_*); every later step walks the list of pixels above the table, not the whole
// image: on a tabletop most pixels are table. Those pixels get their table-frame point once,
// here; the later steps only read it (distances are the same in either frame).
void heights(Frame& f, bool avx2) {
  const auto t0 = Clock::now();
  const int w = f.w;
  const size_t n = f.n;
  const std::vector<Eigen::Vector3f>& rays = f.rays;
  PreprocessScratch& scratch = f.scratch;
  PreprocessResult& res = f.res;
  const Eigen::Matrix3f R = f.T_table_camera.linear();
  const Eigen::Vector3f t = f.T_table_camera.translation();
  const float ux = R(2, 0), uy = R(2, 1), uz = R(2, 2);
  // Padding after the per-pixel buffers: the neighbour steps below read the row under a pixel
  // and up to 16 bytes (4 floats) past it; what lies outside the image is masked out.
  const size_t pad = static_cast<size_t>(w) + kPad;
  std::vector<std::uint8_t>& above = scratch.above;
  above.resize(n + pad);
  std::fill(above.begin() + static_cast<std::ptrdiff_t>(n), above.end(), std::uint8_t{0});  // loads past the last pixel read zeros
  std::vector<std::int32_t>& above_list = scratch.above_list;
  if (above_list.size() < n) above_list.resize(n);  // never shrunk: refilling it would cost a pass
  // Table-frame points of the pixels above the table, in three planes (x, y, z) so that the
  // filter below reads four neighbours of a row with one load each.
  std::vector<float>& X = scratch.point_x;
  std::vector<float>& Y = scratch.point_y;
  std::vector<float>& Z = scratch.point_z;
  X.resize(n + pad), Y.resize(n + pad), Z.resize(n + pad);
  // up · ray per pixel depends only on the rays and the camera's pose, which a pipeline passes
  // unchanged every frame: it is kept in the scratch and recomputed when either changes (the
  // rays are compared with a copy, which costs less than the products). Same float expression,
  // same order as computing it in the pass, so the heights are the same bits. The rays are kept
  // as x, y, z planes too, for the points four at a time.
  // (Not compared when the caller vouches for them: PreprocessScratch::fixed_rays.)
  const bool fixed = scratch.fixed_rays == &rays && scratch.rays_source == &rays;
  if (scratch.rays.size() != n || !(scratch.up == Eigen::Vector3f(ux, uy, uz)) ||
      (!fixed && std::memcmp(scratch.rays.data(), rays.data(), n * sizeof(Eigen::Vector3f)) != 0)) {
    scratch.rays = rays;
    scratch.up = Eigen::Vector3f(ux, uy, uz);
    scratch.up_dot.resize(n);
    scratch.ray_x.resize(n + kPad), scratch.ray_y.resize(n + kPad), scratch.ray_z.resize(n + kPad);
    for (size_t i = 0; i < n; ++i) {
      scratch.up_dot[i] = ux * rays[i].x() + uy * rays[i].y() + uz * rays[i].z();
      scratch.ray_x[i] = rays[i].x(), scratch.ray_y[i] = rays[i].y(), scratch.ray_z[i] = rays[i].z();
    }
  }
  scratch.rays_source = &rays;
  kernels::HeightsPass pass{f.z_of, scratch.up_dot.data(), scratch.ray_x.data(), scratch.ray_y.data(), scratch.ray_z.data(),
                            f.table_height.empty() ? nullptr : f.table_height.data(), &R, &t, f.cfg.height_threshold,
                            f.cfg.images ? res.height.data.data() : nullptr, above.data(), above_list.data(), X.data(), Y.data(), Z.data()};
  size_t i = 0;
  if (avx2) i = kernels::heights_avx2(pass, i, n);
  i = kernels::heights_sse2(pass, i, n);
  kernels::heights_scalar(pass, i, n);
  f.pad = pad;
  f.n_above = pass.count;
  f.z_min = pass.z_min;
  res.table_pixels = pass.valid - static_cast<int>(pass.count);
  res.time_ms_height = ms_since(t0);
}

// The isolated-point filter's disks, for radii up to max_r (the window of neighbour_radius at the
// nearest pixel above the table): the offsets nearest first, as image steps, how many lie within
// each radius, each disk's row half-widths and its rows as byte masks.
struct DiskTables {
  static constexpr int kMaxByteRadius = 7;  // the byte masks' largest radius (16-byte rows)
  int max_r = 1;
  std::vector<Offset> offsets;
  std::vector<std::ptrdiff_t> linear;      // per offset: dy · w + dx
  std::vector<size_t> offsets_within;
  std::vector<int> span_of;
  std::vector<std::uint8_t> disk_bytes;
};

DiskTables disk_tables(const PreprocessConfig& cfg, float z_min, float spacing, int w) {
  DiskTables t;
  const int max_r = t.max_r = std::isfinite(z_min) ? window_radius(cfg.neighbour_radius, z_min, spacing, cfg.max_window_px) : 1;
  std::vector<Offset>& offsets = t.offsets = disk_offsets(max_r);
  std::vector<std::ptrdiff_t>& linear = t.linear;
  linear.resize(offsets.size());
  for (size_t k = 0; k < offsets.size(); ++k) linear[k] = static_cast<std::ptrdiff_t>(offsets[k].dy) * w + offsets[k].dx;
  // offsets_within[r]: how many of the (sorted) offsets lie within radius r.
  std::vector<size_t>& offsets_within = t.offsets_within;
  offsets_within.assign(static_cast<size_t>(max_r) + 1, 0);
  for (int r = 0; r <= max_r; ++r)
    offsets_within[static_cast<size_t>(r)] = static_cast<size_t>(
        std::partition_point(offsets.begin(), offsets.end(), [r](const Offset& o) { return o.d2 <= r * r; }) - offsets.begin());
  // span_of[r · (max_r + 1) + a]: the disk of radius r's half-width in its rows dy = ±a, the
  // largest s with s² + a² ≤ r² (the rows of disk_offsets(r)).
  std::vector<int>& span_of = t.span_of;
  span_of.assign(static_cast<size_t>(max_r + 1) * static_cast<size_t>(max_r + 1), 0);
  for (int rr = 0; rr <= max_r; ++rr)
    for (int a = 0; a <= rr; ++a) {
      int s = 0;
      while ((s + 1) * (s + 1) + a * a <= rr * rr) ++s;
      span_of[static_cast<size_t>(rr * (max_r + 1) + a)] = s;
    }
  // disk_bytes + ((r · 15 + t) · 16): for the disk of radius r ≤ 7, its row dy = row_t − r as a mask
  // of the 2r + 1 bytes from x − r (0xff in the disk's columns |dx| ≤ span, 0 elsewhere).
  constexpr int kMaxByteRadius = DiskTables::kMaxByteRadius;
  std::vector<std::uint8_t>& disk_bytes = t.disk_bytes;
  disk_bytes.assign(static_cast<size_t>(kMaxByteRadius + 1) * 15 * 16, 0);
  for (int rr = 1; rr <= std::min(max_r, kMaxByteRadius); ++rr)
    for (int row_t = 0; row_t <= 2 * rr; ++row_t) {
      const int s = span_of[static_cast<size_t>(rr * (max_r + 1) + std::abs(row_t - rr))];
      std::uint8_t* m = disk_bytes.data() + static_cast<size_t>((rr * 15 + row_t) * 16);
      for (int c = rr - s; c <= rr + s; ++c) m[c] = 0xff;
    }
  return t;
}

// 2. The isolated-point filter, and 3a (the components) in the same pass: see the comment below.
// Leaves the kept pixels (scratch.kept_list, marked 2 in scratch.above) and their disjoint sets
// (scratch.parent).
template <bool kAvx2>
FLOWPUT_INLINE inline void isolated_points(Frame& f) {
  const int w = f.w, h = f.h;
  const size_t n = f.n, pad = f.pad, n_above = f.n_above;
  const float z_min = f.z_min;
  const float* z_of = f.z_of;
  const PreprocessConfig& cfg = f.cfg;
  PreprocessScratch& scratch = f.scratch;
  PreprocessResult& res = f.res;
  std::vector<std::uint8_t>& above = scratch.above;
  const std::vector<std::int32_t>& above_list = scratch.above_list;
  const float* Xp = scratch.point_x.data();
  const float* Yp = scratch.point_y.data();
  const float* Zp = scratch.point_z.data();
  // 2. Isolated points (§4.1.2): min_neighbours others within neighbour_radius in 3D, looked for
  // in the image window that radius covers at this pixel's depth. Each pixel is settled by the
  // cheapest of three exact tests, in this order:
  //   a) its eight neighbours (all inside the disk once its radius is 2 pixels or more): each
  //      8-neighbour pair's distance is computed once, by its upper (or left) pixel, for four
  //      pixels of a row in one SSE2 step, and counted for both pixels of the pair (and kept as
  //      edge bits for the links); on a surface that already finds min_neighbours;
  //   b) the count of pixels above the table in the disk's columns of its rows (sums of bytes
  //      masked by the disk's row, one SSE2 step a row): fewer than min_neighbours others there
  //      and it cannot have them within the disk (a neighbour must be above the table) — most of
  //      the table's noise above the threshold (≈ 5 % of the table, single pixels) goes here;
  //   c) the whole disk, row by row without a branch per pixel (disk_count_sse2 / _avx2): the
  //      distance to every pixel of it, masked to the pixels above the table.
  // Pixels closer to the border than their disk's radius skip a) and b) and walk the disk's
  // offsets, nearest first, stopping at min_neighbours (and so does c) without SSE2); windows over
  // 7 pixels skip b).
  //
  // 3a. Components, in the same pass: a pixel that is kept joins its kept left and three upper
  // 8-neighbours closer than connect_distance (those are settled already: the list is in image
  // order). The distances to them are the ones a) computed; a link that an earlier link implies
  // (the two neighbours are linked to each other) needs no union.
  const auto t0 = Clock::now();
  const float spacing = min_ray_spacing(f.rays, w, h);
  const DiskTables tables = disk_tables(cfg, z_min, spacing, w);
  const int max_r = tables.max_r;
  constexpr int kMaxByteRadius = DiskTables::kMaxByteRadius;
  const std::vector<Offset>& offsets = tables.offsets;
  const std::vector<std::ptrdiff_t>& linear = tables.linear;
  const std::vector<size_t>& offsets_within = tables.offsets_within;
  const std::vector<int>& span_of = tables.span_of;
  const std::vector<std::uint8_t>& disk_bytes = tables.disk_bytes;
  const float r2 = cfg.neighbour_radius * cfg.neighbour_radius;
  const float c2 = cfg.connect_distance * cfg.connect_distance;
  // 1 / (z · spacing) turns metres into pixels at depth z; the radius in pixels is the same
  // ceil(radius / (z · spacing)) window_radius() computes.
  const float radius_over_spacing = cfg.neighbour_radius / spacing;
  // A kept pixel is marked 2 in `above` (still non-zero for the neighbour counts of this step).
  std::vector<std::int32_t>& kept_list = scratch.kept_list;
  if (kept_list.size() < n_above) kept_list.resize(n_above);  // a prefix is used, like above_list
  std::int32_t* kept_out = kept_list.data();
  size_t n_kept = 0;
  const std::uint8_t* K = above.data();  // K[j] == 2: kept
  // Squared distance between the points of pixels i and j, in plain floats (the hot loops). The
  // SSE2 lanes below compute the same expression in the same order, so both agree exactly; and
  // the same for (j, i): a − b is exactly −(b − a), so each pair's distance can be computed once.
  auto dist2 = [Xp, Yp, Zp](size_t i, size_t j) {
    const float dx = Xp[j] - Xp[i], dy = Yp[j] - Yp[i], dz = Zp[j] - Zp[i];
    return dx * dx + dy * dy + dz * dz;
  };
  const int min_nb = cfg.min_neighbours;
  const std::ptrdiff_t* lin = linear.data();
  std::vector<std::int32_t>& parent = scratch.parent;  // disjoint sets, valid for kept pixels only
  parent.resize(n);
  std::int32_t* par = parent.data();
  auto find = [par](std::int32_t a) { return find_root(par, a); };
  auto unite = [par](std::int32_t a, std::int32_t b) { unite_sets(par, a, b); };
  // a) Edge bits (PreprocessScratch::edges): each pair of 8-neighbours is compared once, from
  // its upper (or left) pixel, for four consecutive pixels at a time; a pixel's count is then
  // its own four bits and one bit of each of its left and three upper neighbours.
  std::vector<std::uint8_t>& edge_bits = scratch.edges;
  edge_bits.resize(n + pad, 0);
  std::uint8_t* E = edge_bits.data();
  // Neighbours within neighbour_radius per pixel, counted as each pair is compared: both of its
  // pixels get one (PreprocessScratch::near_count, all zero between calls).
  std::vector<std::uint8_t>& near_count = scratch.near_count;
  near_count.resize(n + pad + 8, 0);
  std::uint8_t* N = near_count.data();
  // Adds `v` to the eight counts at p (little-endian: byte k to p[k]); a count is at most 8, so
  // no byte carries into the next.
  auto add8 = [](std::uint8_t* p, std::uint64_t v) FLOWPUT_INLINE {
    std::uint64_t u;
    std::memcpy(&u, p, 8);
    u += v;
    std::memcpy(p, &u, 8);
  };
  const std::ptrdiff_t forward[4] = {1, w - 1, w, w + 1};  // right, lower left, lower, lower right
  // The edge bits and counts of pixels j … j + 3 (rows past the image read the zero padding; a
  // lane at the end of a row wraps into the next row, and lower left of a row's first pixel is
  // the row's last: only pixels off the image's interior, which a) does not handle, could read
  // those bits and counts). Each above-table pixel's block is made when the list reaches it,
  // before any pixel that reads it; its count is complete then (its left and upper neighbours'
  // blocks came earlier, and its own block holds its right and lower pairs).
  // Byte k of a 32-bit word: bit k of a 4-bit lane mask (little-endian).
  static constexpr std::uint32_t kSpread[16] = {0x00000000, 0x00000001, 0x00000100, 0x00000101, 0x00010000, 0x00010001,
                                                0x00010100, 0x00010101, 0x01000000, 0x01000001, 0x01000100, 0x01000101,
                                                0x01010000, 0x01010001, 0x01010100, 0x01010101};
#if defined(__SSE2__)
  const __m128 vr2 = _mm_set1_ps(r2), vc2 = _mm_set1_ps(c2);
  const __m128i vzero_i = _mm_setzero_si128(), vone_i = _mm_set1_epi8(1);
  // Bits 0–3: which of the bytes at p[0..3] are non-zero (above the table).
  auto above4 = [vzero_i](const std::uint8_t* p) {
    std::uint32_t u;
    std::memcpy(&u, p, 4);
    return ~_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_cvtsi32_si128(static_cast<int>(u)), vzero_i)) & 15;
  };
  auto edges4 = [&](size_t j) FLOWPUT_INLINE {
    const int own = above4(K + j);
    int nb[4];
    for (int d = 0; d < 4; ++d) nb[d] = above4(K + j + static_cast<size_t>(forward[d])) & own;
    // Table noise: a pixel above the table alone among its forward neighbours has no edges (its
    // bits stay 0), which settles most such blocks without a distance.
    if (!(nb[0] | nb[1] | nb[2] | nb[3])) return;
    const __m128 cx = _mm_loadu_ps(Xp + j), cy = _mm_loadu_ps(Yp + j), cz = _mm_loadu_ps(Zp + j);
    std::uint32_t word = 0;
    std::uint64_t near[4];  // per direction: a byte per lane, 1 within neighbour_radius
    for (int d = 0; d < 4; ++d) {
      near[d] = 0;
      if (!nb[d]) continue;
      const size_t o = j + static_cast<size_t>(forward[d]);
      const __m128 dx = _mm_sub_ps(_mm_loadu_ps(Xp + o), cx), dy = _mm_sub_ps(_mm_loadu_ps(Yp + o), cy), dz = _mm_sub_ps(_mm_loadu_ps(Zp + o), cz);
      const __m128 d2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
      near[d] = kSpread[_mm_movemask_ps(_mm_cmplt_ps(d2, vr2)) & nb[d]];
      word |= kSpread[_mm_movemask_ps(_mm_cmplt_ps(d2, vc2)) & nb[d]] << (d + 4);
    }
    std::memcpy(E + j, &word, 4);
    // Pixel j + l's pairs: with j + l + 1 (right), j + l + w − 1, j + l + w, j + l + w + 1.
    add8(N + j, near[0] + near[1] + near[2] + near[3] + (near[0] << 8));
    add8(N + j + static_cast<size_t>(w) - 1, near[1] + (near[2] << 8) + (near[3] << 16));
  };
#else
  auto edges4 = [&](size_t j) FLOWPUT_INLINE {
    for (size_t l = j; l < j + 4; ++l) {
      if (!K[l]) continue;
      int bits = 0;
      for (int d = 0; d < 4; ++d) {
        const size_t o = l + static_cast<size_t>(forward[d]);
        if (!K[o]) continue;
        const float d2 = dist2(l, o);
        bits |= (d2 < c2) << (d + 4);
        if (d2 < r2) ++N[l], ++N[o];
      }
      E[l] = static_cast<std::uint8_t>(bits);
    }
  };
#endif
  (void)kSpread;
  (void)add8;
  size_t next_edges = 0;  // pixels before it have their edge bits
  int image_row = 0;
  std::int32_t row_start = 0;
  // image_row is at least max_r from the top and the bottom, and a row has room for x in [max_r, w − max_r).
  auto inside_row = [max_r, w, h](int row) { return row >= max_r && row < h - max_r && w > 2 * max_r; };
  bool row_inside = inside_row(0);
  for (const std::int32_t pi : std::span<const std::int32_t>(above_list.data(), n_above)) {
    const size_t i = static_cast<size_t>(pi);
    if (pi >= row_start + w) {  // the list is in image order
      do row_start += w, ++image_row;
      while (pi >= row_start + w);
      row_inside = inside_row(image_row);
    }
    const int x = pi - row_start, y = image_row;
    if (i >= next_edges) {
      edges4(i);
      next_edges = i + 4;
    }
    // The disk's radius r = ceil(rf) clamped to [1, max_r], worked out only when a) does not keep
    // the pixel: r ≥ 2 exactly when rf > 1 (and max_r ≥ 2), and a pixel max_r or more from the
    // border is inside any window.
    const float zi = z_of[i];
    auto radius = [radius_over_spacing, zi, max_r] {
      const float rf = radius_over_spacing / zi;
      const int c = static_cast<int>(rf);  // ceil(rf) for rf ≥ 0, without a library call
      return std::clamp(c + (static_cast<float>(c) < rf), 1, max_r);
    };
    int r = 0;
    bool inside = row_inside && static_cast<unsigned>(x - max_r) < static_cast<unsigned>(w - 2 * max_r);  // max_r ≤ x < w − max_r
    bool fast;  // r ≥ 2 and inside: the eight neighbours lie in the disk and have edge bits
    if (inside) {
      // rf > 1 without the division: for positive floats the rounded a / z is > 1 exactly when
      // a > z (a > z means a ≥ z's next float, so a / z ≥ 1 + 2⁻²³ / m > 1 + 2⁻²⁴ with z's
      // mantissa m < 2: it does not round down to 1).
      fast = radius_over_spacing > zi && max_r >= 2;
    } else {
      r = radius();
      inside = x >= r && y >= r && x < w - r && y < h - r;
      fast = r >= 2 && inside;
    }
    int count = 0;
    size_t k = 0;  // the next offset of the disk to look at
    bool kept = false;
    const size_t iw = i - static_cast<size_t>(w);
    if (fast) {
      // a) The eight neighbours' count.
      count = N[i];
      k = 8;  // the first eight offsets (d² = 1 and 2) are these neighbours
      kept = count >= min_nb;
      if (!kept && r == 0) r = radius();
#if defined(__SSE2__)
      if (!kept && r <= kMaxByteRadius) {
        // b) Pixels above the table in the disk's columns of its rows (bytes 0, 1 or 2, one row
        // at a time): no distances.
        const std::uint8_t* mask = disk_bytes.data() + static_cast<size_t>(r * 15 * 16);
        __m128i sum = _mm_setzero_si128();
        const std::uint8_t* row = K + (static_cast<size_t>(y - r) * w + static_cast<size_t>(x - r));
        for (int dy = -r; dy <= r; ++dy, row += w, mask += 16) {
          const __m128i b = _mm_and_si128(_mm_min_epu8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(row)), vone_i),
                                          _mm_loadu_si128(reinterpret_cast<const __m128i*>(mask)));
          sum = _mm_add_epi64(sum, _mm_sad_epu8(b, vzero_i));
        }
        const int in_disk = _mm_cvtsi128_si32(sum) + _mm_cvtsi128_si32(_mm_srli_si128(sum, 8));
        if (in_disk - 1 < min_nb) k = offsets_within[static_cast<size_t>(r)];  // settled: too few
      }
#endif
    }
    if (!kept) {
      // c) The rest of the disk.
      if (r == 0) r = radius();
      const size_t end = offsets_within[static_cast<size_t>(r)];
      if (inside) {
#if defined(__SSE2__)
        // The whole disk, row by row, branch-free (DiskRows): the same pixels and comparisons as
        // the walk below, without its early stop, so count ≥ min_nb exactly when the walk would
        // have reached min_nb — the same decision. The centre counts itself: minus one. (Its
        // eight neighbours are counted again, as N[i] already did: the same pairs, the same bits.)
        if (k < end) {
          const DiskRows rows{K, Xp, Yp, Zp, w, r2};
          const int* span = span_of.data() + static_cast<size_t>(r) * static_cast<size_t>(max_r + 1);
#if FLOWPUT_HEIGHTS_AVX2
          if constexpr (kAvx2)
            count = disk_count_avx2(rows, i, r, span) - 1;
          else
#endif
            count = disk_count_sse2(rows, i, r, span) - 1;
        }
#else
        for (; k < end && count < min_nb; ++k) {
          const size_t j = static_cast<size_t>(pi + lin[k]);
          count += K[j] && dist2(i, j) < r2;
        }
#endif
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
      // Its edge bits go: a set bit of a settled pixel then means it was kept, and the links
      // below read one bit per neighbour instead of the bit and the neighbour's state.
      E[i] = 0;
      ++res.removed_isolated;
      continue;
    }
    above[i] = 2;
    kept_out[n_kept++] = pi;
    par[i] = pi;
    // 3a. Join the kept upper and left neighbours closer than connect_distance. The pixel is a
    // set of its own until its first link, which therefore just hangs it under that neighbour's
    // root (smaller than pi: the smaller index stays the root).
    if (fast) {
      // Links from the edge bits: bits 0–2 up-left, up, up-right, 3 left (kept — a dropped
      // pixel's bits were cleared — and closer than connect_distance). Two of these neighbours
      // that are linked to each other (their own edge bits say so; both kept) are in one set
      // already: the later of them joined the earlier when it was kept. Such a link needs no
      // union.
      const std::uint8_t e_ul = E[iw - 1], e_up = E[iw];
      const int links = (e_ul >> 7) | (e_up >> 5 & 2) | (E[iw + 1] >> 3 & 4) | (E[i - 1] >> 1 & 8);
      if (links) {
        static constexpr std::int8_t kLowest[16] = {-1, 0, 1, 0, 2, 0, 1, 0, 3, 0, 1, 0, 2, 0, 1, 0};
        auto neighbour = [&](int b) { return b < 3 ? pi - w - 1 + b : pi - 1; };
        const int first = kLowest[links];
        par[i] = find(neighbour(first));
        // Links implied by an earlier one (the lower bits are handled first): up by up-left,
        // up-right by up, left by up-left or up.
        const int l0 = links & 1, l1 = links >> 1 & 1;
        const int implied = (l0 & e_ul >> 4) << 1 | (l1 & e_up >> 4) << 2 | ((l0 & e_ul >> 6) | (l1 & e_up >> 5)) << 3;
        for (int rest = links & ~implied & (links - 1); rest; rest &= rest - 1) unite(pi, neighbour(kLowest[rest]));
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
  // Leave the edge bits all zero for the next call: only pixels above the table have any.
  for (const std::int32_t pi : std::span<const std::int32_t>(above_list.data(), n_above)) E[static_cast<size_t>(pi)] = 0, N[static_cast<size_t>(pi)] = 0;
  f.spacing = spacing;
  f.n_kept = n_kept;
  res.time_ms_filter = ms_since(t0);
}

// 2b. Surfaces seen edge-on (`grazing_min_group`, `grazing_gap`). Where the view runs within
// about 20° of a surface — a steep finger seen along its axis — one pixel row along it is
// p / sin α of depth (p the pixel footprint, 2.6 mm at 0.95 m; 7.5 mm at 20°): the disk of
// step 2 then finds only the pixels of the same row, and the finger's last phalanx, its lowest
// pixels, goes. A flying pixel looks the same from one pixel (a depth step to the surface it
// hangs off), but it hangs there alone: mixed pixels along a silhouette get independent depths
// between foreground and background. So a dropped pixel comes back when it is part of a group
// of at least grazing_min_group dropped pixels, 8-neighbours linked within neighbour_radius (a
// row of the surface), of which one has a kept 8-neighbour within grazing_gap (the next row)
// that the surface continues through: the step from the kept pixel before it bends by at most
// grazing_max_bend.
// Each group is decided once, as found (no chains through groups brought back); its pixels
// join the components of their kept neighbours within max(connect_distance, grazing_gap).
// Scalar code shared by both builds: the same bits either way.
void grazing_groups(Frame& f) {
  const PreprocessConfig& cfg = f.cfg;
  if (cfg.grazing_min_group <= 0 || f.n_above == 0) return;
  const int w = f.w, h = f.h;
  PreprocessScratch& scratch = f.scratch;
  std::uint8_t* A = scratch.above.data();  // 1 dropped, 2 kept; here also 3 seen, 4 brought back
  const float* Xp = scratch.point_x.data();
  const float* Yp = scratch.point_y.data();
  const float* Zp = scratch.point_z.data();
  auto dist2 = [Xp, Yp, Zp](size_t i, size_t j) {
    const float dx = Xp[j] - Xp[i], dy = Yp[j] - Yp[i], dz = Zp[j] - Zp[i];
    return dx * dx + dy * dy + dz * dz;
  };
  const float r2 = cfg.neighbour_radius * cfg.neighbour_radius;
  const float g2 = cfg.grazing_gap * cfg.grazing_gap;
  const float link2 = std::max(cfg.connect_distance * cfg.connect_distance, g2);
  const size_t group_min = static_cast<size_t>(cfg.grazing_min_group);
  // The 8-neighbours of pixel (x, y) inside the image, as pixel indices.
  auto for_neighbours = [w, h](std::int32_t pi, auto&& fn) {
    const int x = pi % w, y = pi / w;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int xx = x + dx, yy = y + dy;
        if ((dx | dy) == 0 || xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
        fn(static_cast<size_t>(yy) * static_cast<size_t>(w) + static_cast<size_t>(xx));
      }
  };
  // Whether the step from kept pixel j to dropped pixel i continues the surface: the kept pixel
  // k one more image step back (k = 2j − i) is kept, and the steps k → j and j → i bend by no
  // more than grazing_max_bend (a flying pixel off a surface seen face-on steps along the view
  // ray, at right angles to the surface's own steps).
  const float cos_bend = std::cos(cfg.grazing_max_bend);
  auto continues = [&](size_t i, size_t j) {
    const int xi = static_cast<int>(i % static_cast<size_t>(w)), yi = static_cast<int>(i / static_cast<size_t>(w));
    const int xk = 2 * static_cast<int>(j % static_cast<size_t>(w)) - xi, yk = 2 * static_cast<int>(j / static_cast<size_t>(w)) - yi;
    if (xk < 0 || yk < 0 || xk >= w || yk >= h) return false;
    const size_t k = static_cast<size_t>(yk) * static_cast<size_t>(w) + static_cast<size_t>(xk);
    if (A[k] != 2) return false;
    const float ax = Xp[i] - Xp[j], ay = Yp[i] - Yp[j], az = Zp[i] - Zp[j];
    const float bx = Xp[j] - Xp[k], by = Yp[j] - Yp[k], bz = Zp[j] - Zp[k];
    const float dot = ax * bx + ay * by + az * bz;
    return dot > 0 && dot * dot >= cos_bend * cos_bend * (ax * ax + ay * ay + az * az) * (bx * bx + by * by + bz * bz);
  };
  std::vector<std::int32_t> group, back;
  for (const std::int32_t pi : std::span<const std::int32_t>(scratch.above_list.data(), f.n_above)) {
    if (A[pi] != 1) continue;
    // The group of dropped pixels linked to pi, found breadth first (marked 3 as seen).
    group.assign(1, pi);
    A[pi] = 3;
    bool attached = false;
    for (size_t q = 0; q < group.size(); ++q) {
      const size_t i = static_cast<size_t>(group[q]);
      for_neighbours(group[q], [&](size_t j) {
        if (A[j] == 1 && dist2(i, j) < r2) A[j] = 3, group.push_back(static_cast<std::int32_t>(j));
        attached = attached || (A[j] == 2 && dist2(i, j) < g2 && continues(i, j));
      });
    }
    if (group.size() < group_min || !attached) continue;
    for (const std::int32_t g : group) A[g] = 4;
    back.insert(back.end(), group.begin(), group.end());
  }
  for (const std::int32_t pi : std::span<const std::int32_t>(scratch.above_list.data(), f.n_above))
    if (A[pi] == 3) A[pi] = 1;
  if (back.empty()) return;
  std::sort(back.begin(), back.end());
  std::int32_t* par = scratch.parent.data();
  for (const std::int32_t pi : back) A[pi] = 2, par[pi] = pi;
  // Linked to every kept 8-neighbour (brought back or not) within link2: the sets keep their
  // smallest pixel as the root (unite_sets), as number_components expects.
  for (const std::int32_t pi : back)
    for_neighbours(pi, [&](size_t j) {
      if (A[j] == 2 && dist2(static_cast<size_t>(pi), j) < link2) unite_sets(par, pi, static_cast<std::int32_t>(j));
    });
  // The kept list stays in image order: the pixels brought back merged into it.
  std::vector<std::int32_t>& kept = scratch.kept_list;
  const size_t n_kept = f.n_kept, n_all = n_kept + back.size();
  if (kept.size() < n_all) kept.resize(n_all);
  std::copy(back.begin(), back.end(), kept.begin() + static_cast<std::ptrdiff_t>(n_kept));
  std::inplace_merge(kept.begin(), kept.begin() + static_cast<std::ptrdiff_t>(n_kept), kept.begin() + static_cast<std::ptrdiff_t>(n_all));
  f.n_kept = n_all;
  f.res.removed_isolated -= static_cast<int>(back.size());
}

// 3. Clusters (§4.1.3): the components of 3a, numbered (number_components), merged
// (merge_components) and numbered as clusters (emit_clusters).
//
// a) The components, numbered in image order of their roots (a set's root is its smallest
// pixel, which the list reaches before the set's other pixels), with their sizes and bounds.
struct Components {
  std::vector<std::int32_t> roots;  // per component: its root pixel
  std::vector<std::int32_t> comp_size;
  std::vector<Aabb> box;
  size_t n_comp = 0;
};

Components number_components(Frame& f) {
  const size_t n = f.n, n_kept = f.n_kept;
  PreprocessScratch& scratch = f.scratch;
  std::int32_t* par = scratch.parent.data();
  const float* Xp = scratch.point_x.data();
  const float* Yp = scratch.point_y.data();
  const float* Zp = scratch.point_z.data();
  const std::span<const std::int32_t> kept_pixels(scratch.kept_list.data(), n_kept);
  std::vector<std::int32_t>& comp_of = scratch.root_of;  // per kept pixel: its component's number
  comp_of.resize(n);
  std::int32_t* C = comp_of.data();
  // The loop below calls nothing: with a call in it (push_back) the compiler kept the box's six
  // floats on the stack through the whole loop (every vector register is caller-saved), each
  // pixel's min and max waiting for the previous pixel's store. Its per-component arrays are the
  // scratch's, grown before it to n_kept entries (never more components than kept pixels), and
  // the n_comp it fills are copied to roots, comp_size and box after it.
  if (scratch.comp_root.size() < n_kept)
    scratch.comp_root.resize(n_kept), scratch.comp_size.resize(n_kept), scratch.comp_box.resize(n_kept);
  std::int32_t* comp_root_out = scratch.comp_root.data();
  std::int32_t* comp_size_out = scratch.comp_size.data();
  Aabb* comp_box_out = scratch.comp_box.data();
  size_t n_comp = 0;
  // The current component's size and box are kept in registers while the pixels (in image order)
  // stay in it — a row of a surface — and written back when it changes: std::min(m, p) over the
  // same pixels in the same order as Aabb::extend's cwiseMin, so the same bits.
  size_t cur = 0;
  bool have_cur = false;  // whether the registers hold component `cur`
  std::int32_t cur_size = 0;
  float lo0 = 0, lo1 = 0, lo2 = 0, hi0 = 0, hi1 = 0, hi2 = 0;
  auto flush = [&] {
    if (!have_cur) return;
    comp_size_out[cur] = cur_size;
    float* lo = comp_box_out[cur].min.data();
    float* hi = comp_box_out[cur].max.data();
    lo[0] = lo0, lo[1] = lo1, lo[2] = lo2, hi[0] = hi0, hi[1] = hi1, hi[2] = hi2;
  };
  for (const std::int32_t pi : kept_pixels) {
    const size_t i = static_cast<size_t>(pi);
    // A parent is a smaller kept pixel, which this loop (in image order) has pointed straight at
    // its root already: one step finds the root, and the sets are flat from here on.
    std::int32_t root = par[i];
    if (root != pi) root = par[i] = par[static_cast<size_t>(root)];
    std::int32_t c;
    if (root == pi) {
      c = static_cast<std::int32_t>(n_comp++);
      comp_root_out[c] = pi;
      comp_size_out[c] = 0;
      comp_box_out[c] = Aabb{};
    } else {
      c = C[static_cast<size_t>(root)];
    }
    C[i] = c;
    if (static_cast<size_t>(c) != cur || !have_cur) {
      flush();
      cur = static_cast<size_t>(c), have_cur = true;
      cur_size = comp_size_out[cur];
      const float* lo = comp_box_out[cur].min.data();
      const float* hi = comp_box_out[cur].max.data();
      lo0 = lo[0], lo1 = lo[1], lo2 = lo[2], hi0 = hi[0], hi1 = hi[1], hi2 = hi[2];
    }
    ++cur_size;
    const float px = Xp[i], py = Yp[i], pz = Zp[i];
    lo0 = std::min(lo0, px), lo1 = std::min(lo1, py), lo2 = std::min(lo2, pz);
    hi0 = std::max(hi0, px), hi1 = std::max(hi1, py), hi2 = std::max(hi2, pz);
  }
  flush();
  Components out;
  out.roots.assign(comp_root_out, comp_root_out + n_comp);
  out.comp_size.assign(comp_size_out, comp_size_out + n_comp);
  out.box.assign(comp_box_out, comp_box_out + n_comp);
  out.n_comp = n_comp;
  return out;
}

  // b) Components closer than cluster_tolerance are merged. Only components whose bounding
  // boxes, grown by the tolerance, overlap another's are searched, and only from their edge
  // pixels (a pixel with an 8-neighbour outside its component), in an image window of the
  // tolerance projected at the pixel's depth, sampled every third of its radius. The sampling
  // can miss a part thinner than that stride (≈ 0.7 cm at 95 cm); an approximation that keeps
  // this step under a millisecond.
  //
void merge_components(Frame& f, const Components& cc) {
  const int w = f.w, h = f.h;
  const PreprocessConfig& cfg = f.cfg;
  PreprocessScratch& scratch = f.scratch;
  const float* z_of = f.z_of;
  const float spacing = f.spacing;
  const std::uint8_t* K = scratch.above.data();
  const std::int32_t* C = scratch.root_of.data();
  std::int32_t* par = scratch.parent.data();
  auto find = [par](std::int32_t a) { return find_root(par, a); };
  auto unite = [par](std::int32_t a, std::int32_t b) { unite_sets(par, a, b); };
  const float* Xp = scratch.point_x.data();
  const float* Yp = scratch.point_y.data();
  const float* Zp = scratch.point_z.data();
  auto point = [Xp, Yp, Zp](size_t i) { return Eigen::Vector3f(Xp[i], Yp[i], Zp[i]); };
  const std::span<const std::int32_t> kept_pixels(scratch.kept_list.data(), f.n_kept);
  const std::vector<std::int32_t>& roots = cc.roots;
  const std::vector<Aabb>& box = cc.box;
  auto comp_at = [&](size_t j) { return K[j] == 2 ? C[j] : -1; };
  if (cfg.cluster_tolerance > cfg.connect_distance && roots.size() > 1) {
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
    // Where a component's pixels can be within the tolerance of another: the bounds of its box's
    // overlaps with the others' grown boxes. A pixel outside it is in none of them (one test
    // instead of one per other component).
    std::vector<Aabb> reach(roots.size());
    for (size_t a = 0; a < roots.size(); ++a)
      for (const std::int32_t b : near[a]) {
        const Aabb& g = grown[static_cast<size_t>(b)];
        reach[a].min = reach[a].min.cwiseMin(g.min.cwiseMax(box[a].min));
        reach[a].max = reach[a].max.cwiseMax(g.max.cwiseMin(box[a].max));
      }
    const float t2 = cfg.cluster_tolerance * cfg.cluster_tolerance;
    for (const std::int32_t pi : kept_pixels) {
      const size_t i = static_cast<size_t>(pi);
      const std::int32_t comp = C[i];
      const std::vector<std::int32_t>& others = near[static_cast<size_t>(comp)];
      if (others.empty()) continue;
      const std::int32_t root = roots[static_cast<size_t>(comp)];
      // Only pixels within the tolerance of another component's box can be that close to it, and
      // only components not merged with this one yet need looking for (a pixel within the
      // tolerance of component C lies in C's grown box, so C is among `others`: skipping the
      // pixel when every one of them is merged already changes no union's outcome).
      const Eigen::Vector3f p = point(i);
      const Aabb& reach_c = reach[static_cast<size_t>(comp)];
      // (Six comparisons and-ed without branches: for pixels near a box's side they are unpredictable.)
      const float* lo = reach_c.min.data();
      const float* hi = reach_c.max.data();
      if (!((lo[0] <= p.x()) & (lo[1] <= p.y()) & (lo[2] <= p.z()) & (p.x() <= hi[0]) & (p.y() <= hi[1]) & (p.z() <= hi[2]))) continue;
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
          edge = xx < 0 || yy < 0 || xx >= w || yy >= h || comp_at(static_cast<size_t>(yy) * w + xx) != comp;
        }
      if (!edge) continue;
      const int r = window_radius(cfg.cluster_tolerance, z_of[i], spacing, cfg.max_window_px);
      const int stride = std::max(1, r / 3);
      for (int dy = -r; dy <= r; dy += stride)
        for (int dx = -r; dx <= r; dx += stride) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
          const size_t j = static_cast<size_t>(yy) * w + xx;
          const std::int32_t other = comp_at(j);
          if (other < 0 || other == comp) continue;
          if ((point(j) - p).squaredNorm() < t2) unite(root, roots[static_cast<size_t>(other)]);
        }
    }
  }

}

// c) and the border clusters; fills the result's clusters and per-point outputs.
void emit_clusters(Frame& f, const Components& cc) {
  const int w = f.w, h = f.h;
  const size_t n_kept = f.n_kept, n_comp = cc.n_comp;
  const PreprocessConfig& cfg = f.cfg;
  PreprocessScratch& scratch = f.scratch;
  PreprocessResult& res = f.res;
  const std::uint8_t* K = scratch.above.data();
  const std::int32_t* C = scratch.root_of.data();
  std::int32_t* par = scratch.parent.data();
  auto find = [par](std::int32_t a) { return find_root(par, a); };
  const float* Xp = scratch.point_x.data();
  const float* Yp = scratch.point_y.data();
  const float* Zp = scratch.point_z.data();
  auto point = [Xp, Yp, Zp](size_t i) { return Eigen::Vector3f(Xp[i], Yp[i], Zp[i]); };
  const std::span<const std::int32_t> kept_pixels(scratch.kept_list.data(), n_kept);
  const std::vector<std::int32_t>& roots = cc.roots;
  const std::vector<std::int32_t>& comp_size = cc.comp_size;
  const std::vector<Aabb>& box = cc.box;
  // c) Number the clusters in image order (deterministic), drop the small ones. A cluster is a
  // set of components; its root is its smallest pixel and so the root of its first component
  // (the head): sizes and bounds add up over the components, cluster numbers follow the heads.
  std::vector<std::int32_t> head(n_comp), cluster_of_comp(n_comp, -1);
  std::vector<std::int32_t> cluster_size(n_comp, 0);
  std::vector<Aabb> cluster_box(n_comp);
  for (size_t k = 0; k < n_comp; ++k) {
    const std::int32_t hk = C[static_cast<size_t>(find(roots[k]))];
    head[k] = hk;
    cluster_size[static_cast<size_t>(hk)] += comp_size[k];
    Aabb& cb = cluster_box[static_cast<size_t>(hk)];
    cb.min = cb.min.cwiseMin(box[k].min), cb.max = cb.max.cwiseMax(box[k].max);
  }
  for (size_t k = 0; k < n_comp; ++k) {
    if (head[k] != static_cast<std::int32_t>(k)) continue;
    if (cluster_size[k] < cfg.min_cluster_points) {
      res.removed_small += cluster_size[k];
      continue;
    }
    cluster_of_comp[k] = static_cast<std::int32_t>(res.clusters.size());
    Cluster& c = res.clusters.emplace_back();
    c.pixels.resize(static_cast<size_t>(cluster_size[k]));
    c.points_table.resize(static_cast<size_t>(cluster_size[k]));
    c.bounds_table = cluster_box[k];
  }
  for (size_t k = 0; k < n_comp; ++k) cluster_of_comp[k] = cluster_of_comp[static_cast<size_t>(head[k])];
  res.above_pixels.assign(kept_pixels.begin(), kept_pixels.end());
  res.above_points_table.resize(n_kept);
  res.above_cluster.resize(n_kept);
  // Where each cluster's next pixel and point go (its vectors are sized already).
  std::vector<int*> next_pixel(res.clusters.size());
  std::vector<Eigen::Vector3f*> next_point(res.clusters.size());
  for (size_t k = 0; k < res.clusters.size(); ++k) next_pixel[k] = res.clusters[k].pixels.data(), next_point[k] = res.clusters[k].points_table.data();
  const std::int32_t* cluster_of = cluster_of_comp.data();
  std::int32_t* labels_out = cfg.images ? res.labels.data.data() : nullptr;
  Eigen::Vector3f* points_out = res.above_points_table.data();
  std::int32_t* cluster_out = res.above_cluster.data();
  // The current cluster's output pointers are kept in registers while the pixels (image order)
  // stay in it, and written back when it changes: incremented through memory, each pixel's store
  // waited for the previous pixel's.
  std::int32_t cur_k = -1;
  int* pix_out = nullptr;
  Eigen::Vector3f* pt_out = nullptr;
  for (size_t q = 0; q < n_kept; ++q) {
    const std::int32_t pi = kept_pixels[q];
    const size_t i = static_cast<size_t>(pi);
    const Eigen::Vector3f p_table = point(i);
    points_out[q] = p_table;
    const std::int32_t k = cluster_of[static_cast<size_t>(C[i])];
    cluster_out[q] = k;
    if (k < 0) continue;
    if (k != cur_k) {
      if (cur_k >= 0) next_pixel[static_cast<size_t>(cur_k)] = pix_out, next_point[static_cast<size_t>(cur_k)] = pt_out;
      cur_k = k, pix_out = next_pixel[static_cast<size_t>(k)], pt_out = next_point[static_cast<size_t>(k)];
    }
    *pix_out++ = pi;
    *pt_out++ = p_table;
    if (labels_out) labels_out[i] = k;
  }
  // Border clusters (bodies): any of their pixels within border_margin_px of the image border,
  // looked for in those bands only.
  const int m = std::min({cfg.border_margin_px, w, h});
  if (m > 0 && !res.clusters.empty()) {
    auto mark = [&](int x, int y) {
      const size_t j = static_cast<size_t>(y) * w + x;
      if (K[j] != 2) return;
      const std::int32_t k = cluster_of_comp[static_cast<size_t>(C[j])];
      if (k >= 0) res.clusters[static_cast<size_t>(k)].touches_border = true;
    };
    for (int y = 0; y < h; ++y) {
      if (y < m || y >= h - m) {
        for (int x = 0; x < w; ++x) mark(x, y);
      } else {
        for (int x = 0; x < m; ++x) mark(x, y);
        for (int x = w - m; x < w; ++x) mark(x, y);
      }
    }
  }
}

// preprocess() below: the stages in order. Compiled twice (preprocess_avx2, preprocess_baseline;
// the first is taken when the CPU has AVX2 and the scratch allows it): the isolated-point filter's
// SSE2 intrinsics get the three-operand VEX forms there (no register copies, unaligned loads
// folded into the operations) and its disk count the AVX2 kernel. Only the encoding changes: the
// same float operations in the same order (AVX2 does not enable FMA, so no multiply and add are
// fused), so the same bits.
template <bool kAvx2>
FLOWPUT_INLINE inline PreprocessResult preprocess_body(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays,
                                                       const Pose& T_table_camera, const PreprocessConfig& cfg, PreprocessScratch& scratch,
                                                       std::span<const float> table_height) {
  const int w = depth.width, h = depth.height;
  const size_t n = depth.size();
  if (rays.size() != n)
    throw std::invalid_argument("preprocess: " + std::to_string(rays.size()) + " rays for a " + std::to_string(w) + "×" +
                                std::to_string(h) + " depth image");
  if (!table_height.empty() && table_height.size() != n)
    throw std::invalid_argument("preprocess: " + std::to_string(table_height.size()) + " table heights for a " + std::to_string(w) + "×" +
                                std::to_string(h) + " depth image");
  PreprocessResult res;
  if (cfg.images) {
    res.height = Image<float>(w, h, std::numeric_limits<float>::quiet_NaN());
    res.labels = Image<std::int32_t>(w, h, -1);
  }
  if (n == 0) return res;
  Frame f{depth, rays, T_table_camera, cfg, scratch, table_height, res};
  f.w = w, f.h = h, f.n = n, f.z_of = depth.data.data();
  heights(f, kAvx2);
  isolated_points<kAvx2>(f);
  {
    const auto t_grazing = Clock::now();
    grazing_groups(f);
    res.time_ms_filter += ms_since(t_grazing);
  }
  const auto t0 = Clock::now();
  const Components cc = number_components(f);
  merge_components(f, cc);
  emit_clusters(f, cc);
  res.time_ms_cluster = ms_since(t0);
  return res;
}

PreprocessResult preprocess_baseline(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays, const Pose& T_table_camera,
                                     const PreprocessConfig& cfg, PreprocessScratch& scratch, std::span<const float> table_height) {
  return preprocess_body<false>(depth, rays, T_table_camera, cfg, scratch, table_height);
}

#if FLOWPUT_HEIGHTS_AVX2
__attribute__((target("avx2"))) PreprocessResult preprocess_avx2(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays,
                                                                 const Pose& T_table_camera, const PreprocessConfig& cfg,
                                                                 PreprocessScratch& scratch, std::span<const float> table_height) {
  return preprocess_body<true>(depth, rays, T_table_camera, cfg, scratch, table_height);
}
#endif

}  // namespace

PreprocessResult preprocess(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays, const Pose& T_table_camera,
                            const PreprocessConfig& cfg) {
  PreprocessScratch scratch;
  return preprocess(depth, rays, T_table_camera, cfg, scratch);
}

PreprocessResult preprocess(const DepthImage& depth, const std::vector<Eigen::Vector3f>& rays, const Pose& T_table_camera,
                            const PreprocessConfig& cfg, PreprocessScratch& scratch, std::span<const float> table_height) {
#if FLOWPUT_HEIGHTS_AVX2
  if (scratch.avx2 && kernels::have_avx2()) return preprocess_avx2(depth, rays, T_table_camera, cfg, scratch, table_height);
#endif
  return preprocess_baseline(depth, rays, T_table_camera, cfg, scratch, table_height);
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
