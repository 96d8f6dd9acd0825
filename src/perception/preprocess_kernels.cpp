#include "perception/preprocess_kernels.hpp"

#include <algorithm>

namespace flowput::perception::kernels {

#if FLOWPUT_HEIGHTS_AVX2
bool have_avx2() {
  static const bool yes = __builtin_cpu_supports("avx2");
  return yes;
}

__attribute__((target("avx2"))) size_t heights_avx2(HeightsPass& a, size_t from, size_t n) {
  const Eigen::Matrix3f& R = *a.R;
  const Eigen::Vector3f& t = *a.t;
  const __m256 vup0 = _mm256_set1_ps(t.z()), vthr = _mm256_set1_ps(a.threshold), vzero = _mm256_setzero_ps();
  const __m256 vinf = _mm256_set1_ps(std::numeric_limits<float>::infinity()), vnan = _mm256_set1_ps(std::numeric_limits<float>::quiet_NaN());
  const __m256 r00 = _mm256_set1_ps(R(0, 0)), r01 = _mm256_set1_ps(R(0, 1)), r02 = _mm256_set1_ps(R(0, 2)), tx = _mm256_set1_ps(t.x());
  const __m256 r10 = _mm256_set1_ps(R(1, 0)), r11 = _mm256_set1_ps(R(1, 1)), r12 = _mm256_set1_ps(R(1, 2)), ty = _mm256_set1_ps(t.y());
  const __m256 r20 = _mm256_set1_ps(R(2, 0)), r21 = _mm256_set1_ps(R(2, 1)), r22 = _mm256_set1_ps(R(2, 2)), tz = _mm256_set1_ps(t.z());
  const __m256i vone = _mm256_set1_epi8(1);
  // packs work within 128-bit halves: this puts the four groups' bytes back in pixel order.
  const __m256i order = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
  __m256i vvalid = _mm256_setzero_si256();
  __m256 vzmin = vinf;
  const float *Z = a.z, *D = a.up_dot, *T = a.table;
  float* H = a.height;
  size_t count = a.count;
  size_t i = from;
  for (; i + 32 <= n; i += 32) {
    __m256 z[4], above[4];
    for (int g = 0; g < 4; ++g) {
      const size_t j = i + 8 * static_cast<size_t>(g);
      z[g] = _mm256_loadu_ps(Z + j);
      __m256 ht = _mm256_add_ps(_mm256_mul_ps(z[g], _mm256_loadu_ps(D + j)), vup0);
      if (T) ht = _mm256_sub_ps(ht, _mm256_loadu_ps(T + j));
      const __m256 valid = _mm256_and_ps(_mm256_cmp_ps(z[g], vzero, _CMP_GT_OQ), _mm256_cmp_ps(z[g], vinf, _CMP_LT_OQ));  // NaN: false
      above[g] = _mm256_and_ps(valid, _mm256_cmp_ps(ht, vthr, _CMP_GT_OQ));
      if (H) _mm256_storeu_ps(H + j, _mm256_or_ps(_mm256_and_ps(valid, ht), _mm256_andnot_ps(valid, vnan)));
      vvalid = _mm256_sub_epi32(vvalid, _mm256_castps_si256(valid));
    }
    const __m256i bytes = _mm256_permutevar8x32_epi32(
        _mm256_packs_epi16(_mm256_packs_epi32(_mm256_castps_si256(above[0]), _mm256_castps_si256(above[1])),
                           _mm256_packs_epi32(_mm256_castps_si256(above[2]), _mm256_castps_si256(above[3]))),
        order);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(a.above + i), _mm256_and_si256(bytes, vone));
    unsigned mask = static_cast<unsigned>(_mm256_movemask_epi8(bytes));
    if (!mask) continue;
    for (int g = 0; g < 4; ++g) {
      if (!(mask >> (8 * g) & 0xff)) continue;
      const size_t j = i + 8 * static_cast<size_t>(g);
      const __m256 px = _mm256_mul_ps(z[g], _mm256_loadu_ps(a.ray_x + j)), py = _mm256_mul_ps(z[g], _mm256_loadu_ps(a.ray_y + j)),
                   pz = _mm256_mul_ps(z[g], _mm256_loadu_ps(a.ray_z + j));
      _mm256_storeu_ps(a.px + j, _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(r00, px), _mm256_mul_ps(r01, py)), _mm256_mul_ps(r02, pz)), tx));
      _mm256_storeu_ps(a.py + j, _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(r10, px), _mm256_mul_ps(r11, py)), _mm256_mul_ps(r12, pz)), ty));
      _mm256_storeu_ps(a.pz + j, _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(r20, px), _mm256_mul_ps(r21, py)), _mm256_mul_ps(r22, pz)), tz));
      vzmin = _mm256_min_ps(vzmin, _mm256_or_ps(_mm256_and_ps(above[g], z[g]), _mm256_andnot_ps(above[g], vinf)));
    }
    while (mask) {
      a.list[count++] = static_cast<std::int32_t>(i + static_cast<size_t>(__builtin_ctz(mask)));
      mask &= mask - 1;
    }
  }
  alignas(32) std::int32_t lanes[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(lanes), vvalid);
  alignas(32) float zl[8];
  _mm256_store_ps(zl, vzmin);
  for (int l = 0; l < 8; ++l) a.valid += lanes[l], a.z_min = std::min(a.z_min, zl[l]);
  a.count = count;
  return i;
}
#else
bool have_avx2() { return false; }
size_t heights_avx2(HeightsPass&, size_t from, size_t) { return from; }
#endif

size_t heights_sse2(HeightsPass& a, size_t from, size_t n) {
  size_t i = from;
#if defined(__SSE2__)
  // Sixteen pixels at a time: heights compared in lanes, the masks packed into the bytes of the
  // above mask; the table-frame points of each group of four holding a pixel above (all four
  // written, read only where above) and the indices of those pixels from the bit mask.
  constexpr float kInfinity = std::numeric_limits<float>::infinity(), kNaN = std::numeric_limits<float>::quiet_NaN();
  const Eigen::Matrix3f& R = *a.R;
  const Eigen::Vector3f& t = *a.t;
  const float* z_of = a.z;
  const float *D = a.up_dot, *T = a.table;
  const float *RX = a.ray_x, *RY = a.ray_y, *RZ = a.ray_z;
  float *Xo = a.px, *Yo = a.py, *Zo = a.pz;
  float* H = a.height;
  std::uint8_t* A = a.above;
  std::int32_t* L = a.list;
  size_t count = a.count;
  const __m128 vup0 = _mm_set1_ps(t.z());
  const __m128 vthr = _mm_set1_ps(a.threshold), vzero = _mm_setzero_ps(), vinf = _mm_set1_ps(kInfinity), vnan = _mm_set1_ps(kNaN);
  const __m128 r00 = _mm_set1_ps(R(0, 0)), r01 = _mm_set1_ps(R(0, 1)), r02 = _mm_set1_ps(R(0, 2)), tx = _mm_set1_ps(t.x());
  const __m128 r10 = _mm_set1_ps(R(1, 0)), r11 = _mm_set1_ps(R(1, 1)), r12 = _mm_set1_ps(R(1, 2)), ty = _mm_set1_ps(t.y());
  const __m128 r20 = _mm_set1_ps(R(2, 0)), r21 = _mm_set1_ps(R(2, 1)), r22 = _mm_set1_ps(R(2, 2)), tz = _mm_set1_ps(t.z());
  const __m128i vone = _mm_set1_epi8(1);
  __m128i vvalid = _mm_setzero_si128();  // valid pixels per lane
  __m128 vzmin = vinf;
  // Heights of pixels j … j + 3: `above` the lanes above the table.
  auto heights4 = [&](size_t j, __m128& z, __m128& above) FLOWPUT_INLINE {
    z = _mm_loadu_ps(z_of + j);
    __m128 ht = _mm_add_ps(_mm_mul_ps(z, _mm_loadu_ps(D + j)), vup0);
    if (T) ht = _mm_sub_ps(ht, _mm_loadu_ps(T + j));
    const __m128 valid = _mm_and_ps(_mm_cmpgt_ps(z, vzero), _mm_cmplt_ps(z, vinf));  // NaN compares false
    above = _mm_and_ps(valid, _mm_cmpgt_ps(ht, vthr));
    if (H) _mm_storeu_ps(H + j, _mm_or_ps(_mm_and_ps(valid, ht), _mm_andnot_ps(valid, vnan)));
    vvalid = _mm_sub_epi32(vvalid, _mm_castps_si128(valid));
  };
  // R (z ray) + t for pixels j … j + 3, summed in the order Eigen's product sums (the same bits
  // as the scalar expression in heights_scalar).
  auto points4 = [&](size_t j, __m128 z, __m128 above) FLOWPUT_INLINE {
    const __m128 px = _mm_mul_ps(z, _mm_loadu_ps(RX + j)), py = _mm_mul_ps(z, _mm_loadu_ps(RY + j)), pz = _mm_mul_ps(z, _mm_loadu_ps(RZ + j));
    _mm_storeu_ps(Xo + j, _mm_add_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(r00, px), _mm_mul_ps(r01, py)), _mm_mul_ps(r02, pz)), tx));
    _mm_storeu_ps(Yo + j, _mm_add_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(r10, px), _mm_mul_ps(r11, py)), _mm_mul_ps(r12, pz)), ty));
    _mm_storeu_ps(Zo + j, _mm_add_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(r20, px), _mm_mul_ps(r21, py)), _mm_mul_ps(r22, pz)), tz));
    vzmin = _mm_min_ps(vzmin, _mm_or_ps(_mm_and_ps(above, z), _mm_andnot_ps(above, vinf)));
  };
  for (; i + 16 <= n; i += 16) {
    __m128 z0, z1, z2, z3, a0, a1, a2, a3;
    heights4(i, z0, a0), heights4(i + 4, z1, a1), heights4(i + 8, z2, a2), heights4(i + 12, z3, a3);
    const __m128i bytes = _mm_packs_epi16(_mm_packs_epi32(_mm_castps_si128(a0), _mm_castps_si128(a1)),
                                          _mm_packs_epi32(_mm_castps_si128(a2), _mm_castps_si128(a3)));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(A + i), _mm_and_si128(bytes, vone));
    unsigned mask = static_cast<unsigned>(_mm_movemask_epi8(bytes));
    if (!mask) continue;
    if (mask & 0x000f) points4(i, z0, a0);
    if (mask & 0x00f0) points4(i + 4, z1, a1);
    if (mask & 0x0f00) points4(i + 8, z2, a2);
    if (mask & 0xf000) points4(i + 12, z3, a3);
    while (mask) {
      L[count++] = static_cast<std::int32_t>(i + static_cast<size_t>(__builtin_ctz(mask)));
      mask &= mask - 1;
    }
  }
  alignas(16) std::int32_t lanes[4];
  _mm_store_si128(reinterpret_cast<__m128i*>(lanes), vvalid);
  a.valid += lanes[0] + lanes[1] + lanes[2] + lanes[3];
  alignas(16) float zl[4];
  _mm_store_ps(zl, vzmin);
  a.z_min = std::min({a.z_min, zl[0], zl[1], zl[2], zl[3]});
  a.count = count;
#else
  (void)a, (void)n;
#endif
  return i;
}

void heights_scalar(HeightsPass& a, size_t from, size_t n) {
  constexpr float kInfinity = std::numeric_limits<float>::infinity(), kNaN = std::numeric_limits<float>::quiet_NaN();
  const Eigen::Matrix3f& R = *a.R;
  const Eigen::Vector3f& t = *a.t;
  const float up0 = t.z();
  for (size_t i = from; i < n; ++i) {
    const float z = a.z[i];
    const bool valid = z > 0.0f && z < kInfinity;  // false for no depth and NaN
    float ht = z * a.up_dot[i] + up0;
    if (a.table) ht -= a.table[i];
    const bool above = valid && ht > a.threshold;
    if (a.height) a.height[i] = valid ? ht : kNaN;
    a.above[i] = above;
    a.valid += valid;
    if (!above) continue;
    a.list[a.count++] = static_cast<std::int32_t>(i);
    const float px = z * a.ray_x[i], py = z * a.ray_y[i], pz = z * a.ray_z[i];
    a.px[i] = R(0, 0) * px + R(0, 1) * py + R(0, 2) * pz + t.x();
    a.py[i] = R(1, 0) * px + R(1, 1) * py + R(1, 2) * pz + t.y();
    a.pz[i] = R(2, 0) * px + R(2, 1) * py + R(2, 2) * pz + t.z();
    a.z_min = std::min(a.z_min, z);
  }
}

}  // namespace flowput::perception::kernels
