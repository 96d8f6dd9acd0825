#pragma once
// The SIMD kernels of preprocess (preprocess.hpp): the heights pass over the whole image (SSE2,
// and AVX2 chosen at run time: the build stays baseline x86-64) and the isolated-point filter's
// branch-free disk count (SSE2, AVX2). Every kernel computes the same float operations in the
// same order as the scalar code it stands for (a multiply and an add, never fused: no FMA is
// enabled), so each gives the same bits as the others and as the scalar pass.
//
// The disk counts are inline (called once per pixel from the filter's loop); the heights passes
// are plain functions (one call a frame).
#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define FLOWPUT_HEIGHTS_AVX2 1
#endif

// The hot per-pixel lambdas must be inlined (GCC left some as calls, their SSE2 values passed
// through memory).
#if defined(__GNUC__)
#define FLOWPUT_INLINE __attribute__((always_inline))
#else
#define FLOWPUT_INLINE
#endif

namespace flowput::perception::kernels {

// Whether the CPU has AVX2 (asked once).
bool have_avx2();

// Step 1 of preprocess over pixels [from, n): per pixel the height above the table,
//   ht = z · up_dot + t.z (− table[i] with a per-pixel table model: table_model.hpp),
// valid when 0 < z < ∞; above when valid and ht > threshold. Writes height (NaN invalid; skipped
// when null), above (0 / 1), the indices of the pixels above (list, from count on) and their
// table-frame points R (z ray) + t (px, py, pz; a whole group of 4 or 8 pixels is written when
// one of them is above). Counts the valid pixels and keeps the smallest depth of a pixel above.
struct HeightsPass {
  const float *z, *up_dot, *ray_x, *ray_y, *ray_z;
  const float* table;  // per pixel: the table's height above the plane; nullptr: the plane itself
  const Eigen::Matrix3f* R;
  const Eigen::Vector3f* t;
  float threshold;
  float* height;  // nullptr: no height image
  std::uint8_t* above;
  std::int32_t* list;
  float *px, *py, *pz;
  size_t count = 0;
  int valid = 0;
  float z_min = std::numeric_limits<float>::infinity();
};

// 32 pixels a step from `from` while whole steps fit; returns where it stopped. Only when
// have_avx2().
size_t heights_avx2(HeightsPass& a, size_t from, size_t n);
// 16 pixels a step (SSE2; without SSE2 it returns `from`); returns where it stopped.
size_t heights_sse2(HeightsPass& a, size_t from, size_t n);
// One pixel a step, to n.
void heights_scalar(HeightsPass& a, size_t from, size_t n);

// The isolated-point filter's disk counted row by row, without a branch per pixel of it (step 2
// c) below): for each row dy of the disk of radius r, the columns |dx| ≤ span[|dy|] (the largest
// s with s² + dy² ≤ r²: the offsets disk_offsets(r) holds, and the centre), in lanes masked by
// that span and by the pixel being above the table (K ≠ 0), each lane's squared distance the same
// float expression as dist2 in preprocess.cpp (differences j − i, squares summed x, y, z; no
// FMA), so the same comparisons as the offset walk. Returns how many pixels j of the disk, the
// centre included (K[i] ≠ 0, distance 0), have K[j] ≠ 0 and dist2(i, j) < r2. The caller
// guarantees the disk lies in the image; the lanes past a row's span read at most 7 floats and
// bytes past it (inside the buffers' padding), masked out.
struct DiskRows {
  const std::uint8_t* K;
  const float *X, *Y, *Z;
  std::ptrdiff_t w;
  float r2;
};

// kFirstLanes + 8 - m: a mask of the first m (≤ 8) 32-bit lanes.
alignas(32) inline constexpr std::int32_t kFirstLanes[16] = {-1, -1, -1, -1, -1, -1, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0};

#if defined(__SSE2__)
FLOWPUT_INLINE inline int disk_count_sse2(const DiskRows& d, size_t i, int r, const int* span) {
  const __m128 cx = _mm_set1_ps(d.X[i]), cy = _mm_set1_ps(d.Y[i]), cz = _mm_set1_ps(d.Z[i]), vr2 = _mm_set1_ps(d.r2);
  const __m128i zero = _mm_setzero_si128();
  __m128i acc = zero;  // per lane: minus the hits
  for (int dy = -r; dy <= r; ++dy) {
    const int s = span[dy < 0 ? -dy : dy];
    const int len = 2 * s + 1;
    size_t j = static_cast<size_t>(static_cast<std::ptrdiff_t>(i) + dy * d.w - s);
    for (int c = 0; c < len; c += 4, j += 4) {
      const __m128 lanes = _mm_loadu_ps(reinterpret_cast<const float*>(kFirstLanes + 8 - std::min(4, len - c)));
      std::uint32_t kb;
      std::memcpy(&kb, d.K + j, 4);
      __m128i table = _mm_cmpeq_epi8(_mm_cvtsi32_si128(static_cast<int>(kb)), zero);  // bytes: K == 0
      table = _mm_unpacklo_epi8(table, table);
      table = _mm_unpacklo_epi16(table, table);  // 32-bit lanes: K == 0
      const __m128 ex = _mm_sub_ps(_mm_loadu_ps(d.X + j), cx), ey = _mm_sub_ps(_mm_loadu_ps(d.Y + j), cy),
                   ez = _mm_sub_ps(_mm_loadu_ps(d.Z + j), cz);
      const __m128 d2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(ex, ex), _mm_mul_ps(ey, ey)), _mm_mul_ps(ez, ez));
      const __m128 hit = _mm_andnot_ps(_mm_castsi128_ps(table), _mm_and_ps(_mm_cmplt_ps(d2, vr2), lanes));
      acc = _mm_sub_epi32(acc, _mm_castps_si128(hit));
    }
  }
  acc = _mm_add_epi32(acc, _mm_srli_si128(acc, 8));
  acc = _mm_add_epi32(acc, _mm_srli_si128(acc, 4));
  return _mm_cvtsi128_si32(acc);
}
#endif

#if FLOWPUT_HEIGHTS_AVX2
// acc minus the hits among pixels j … j + 7, the first m of them in the disk (AVX2).
__attribute__((target("avx2"))) FLOWPUT_INLINE inline __m256i disk_lanes8(const DiskRows& d, size_t j, int m, __m256 cx, __m256 cy, __m256 cz,
                                                                        __m256 vr2, __m256i acc) {
  const __m256 lanes = _mm256_loadu_ps(reinterpret_cast<const float*>(kFirstLanes + 8 - std::min(8, m)));
  const __m256i table =
      _mm256_cmpeq_epi32(_mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(d.K + j))), _mm256_setzero_si256());
  const __m256 ex = _mm256_sub_ps(_mm256_loadu_ps(d.X + j), cx), ey = _mm256_sub_ps(_mm256_loadu_ps(d.Y + j), cy),
               ez = _mm256_sub_ps(_mm256_loadu_ps(d.Z + j), cz);
  const __m256 d2 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(ex, ex), _mm256_mul_ps(ey, ey)), _mm256_mul_ps(ez, ez));
  const __m256 hit = _mm256_andnot_ps(_mm256_castsi256_ps(table), _mm256_and_ps(_mm256_cmp_ps(d2, vr2, _CMP_LT_OQ), lanes));
  return _mm256_sub_epi32(acc, _mm256_castps_si256(hit));
}

// The same, eight lanes a step (AVX2; inlined into preprocess_avx2 only).
__attribute__((target("avx2"))) inline int disk_count_avx2(const DiskRows& d, size_t i, int r, const int* span) {
  const __m256 cx = _mm256_set1_ps(d.X[i]), cy = _mm256_set1_ps(d.Y[i]), cz = _mm256_set1_ps(d.Z[i]), vr2 = _mm256_set1_ps(d.r2);
  const __m256i zero = _mm256_setzero_si256();
  __m256i acc = zero;
  // Row 0, then rows ±a together (a radius up to 4 has rows of at most 7 pixels there: one step).
  const std::ptrdiff_t c0 = static_cast<std::ptrdiff_t>(i);
  for (int c = 0, len = 2 * span[0] + 1; c < len; c += 8) acc = disk_lanes8(d, static_cast<size_t>(c0 - span[0] + c), len - c, cx, cy, cz, vr2, acc);
  for (int a = 1; a <= r; ++a) {
    const int s = span[a], len = 2 * s + 1;
    const std::ptrdiff_t up = c0 - a * d.w - s, down = c0 + a * d.w - s;
    for (int c = 0; c < len; c += 8) {
      acc = disk_lanes8(d, static_cast<size_t>(up + c), len - c, cx, cy, cz, vr2, acc);
      acc = disk_lanes8(d, static_cast<size_t>(down + c), len - c, cx, cy, cz, vr2, acc);
    }
  }
  __m128i a = _mm_add_epi32(_mm256_castsi256_si128(acc), _mm256_extracti128_si256(acc, 1));
  a = _mm_add_epi32(a, _mm_srli_si128(a, 8));
  a = _mm_add_epi32(a, _mm_srli_si128(a, 4));
  return _mm_cvtsi128_si32(a);
}
#endif

}  // namespace flowput::perception::kernels
