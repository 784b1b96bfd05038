#pragma once
// AVX2 mapping of the width-neutral vector vocabulary used by kernel.inl: 8 lanes.
#include <immintrin.h>

#include <cstddef>
#include <cstdint>

#ifndef __AVX2__
#error "isa_avx2.h needs -mavx2"
#endif

namespace tr::avx2 {

inline constexpr int kLanes = 8;
using vf = __m256;
using vi = __m256i;
using vm = __m256i;

static inline vf vf_set1(float a) { return _mm256_set1_ps(a); }
static inline vi vi_set1(int32_t a) { return _mm256_set1_epi32(a); }
static inline vi vi_lanes() { return _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7); }
static inline vf vf_add(vf a, vf b) { return _mm256_add_ps(a, b); }
static inline vf vf_sub(vf a, vf b) { return _mm256_sub_ps(a, b); }
static inline vf vf_mul(vf a, vf b) { return _mm256_mul_ps(a, b); }
static inline vf vf_div(vf a, vf b) { return _mm256_div_ps(a, b); }
static inline vf vf_sqrt(vf a) { return _mm256_sqrt_ps(a); }
static inline vf vf_max(vf a, vf b) { return _mm256_max_ps(a, b); }
static inline vf vf_min(vf a, vf b) { return _mm256_min_ps(a, b); }
static inline vf vf_floor(vf a) { return _mm256_floor_ps(a); }
static inline vf vf_from_vi(vi a) { return _mm256_cvtepi32_ps(a); }
static inline vi vi_cvtt(vf a) { return _mm256_cvttps_epi32(a); }
static inline vi vi_add(vi a, vi b) { return _mm256_add_epi32(a, b); }
static inline vi vi_sub(vi a, vi b) { return _mm256_sub_epi32(a, b); }
static inline vi vi_mullo(vi a, vi b) { return _mm256_mullo_epi32(a, b); }
static inline vi vi_and(vi a, vi b) { return _mm256_and_si256(a, b); }
static inline vi vi_or(vi a, vi b) { return _mm256_or_si256(a, b); }
static inline vi vi_min(vi a, vi b) { return _mm256_min_epi32(a, b); }
static inline vi vi_max(vi a, vi b) { return _mm256_max_epi32(a, b); }
template <int N> static inline vi vi_sll(vi a) { return _mm256_slli_epi32(a, N); }
template <int N> static inline vi vi_srl(vi a) { return _mm256_srli_epi32(a, N); }

static inline vm m_gt_f(vf a, vf b) { return _mm256_castps_si256(_mm256_cmp_ps(a, b, _CMP_GT_OQ)); }
static inline vm m_ge_i(vi a, vi b) { return _mm256_xor_si256(_mm256_cmpgt_epi32(b, a), _mm256_set1_epi32(-1)); }
static inline vm m_lt_i(vi a, vi b) { return _mm256_cmpgt_epi32(b, a); }
static inline vm m_all() { return _mm256_set1_epi32(-1); }  // every lane
static inline vm m_and(vm a, vm b) { return _mm256_and_si256(a, b); }
static inline vm m_andnot(vm a, vm b) { return _mm256_andnot_si256(a, b); }  // b and not a
static inline vm m_eq_i(vi a, vi b) { return _mm256_cmpeq_epi32(a, b); }
static inline unsigned m_bits(vm a) { return static_cast<unsigned>(_mm256_movemask_ps(_mm256_castsi256_ps(a))); }
// Lane i gets lane i - 1 of a, lane 0 gets 0.
static inline vi vi_lane_up(vi a) {
  return _mm256_blend_epi32(_mm256_permutevar8x32_epi32(a, _mm256_setr_epi32(0, 0, 1, 2, 3, 4, 5, 6)), _mm256_setzero_si256(), 1);
}
static inline bool m_any(vm a) { return !_mm256_testz_si256(a, a); }
static inline int m_count(vm a) { return __builtin_popcount(static_cast<unsigned>(_mm256_movemask_ps(_mm256_castsi256_ps(a)))); }
static inline vf blend_f(vm m, vf old_value, vf new_value) { return _mm256_blendv_ps(old_value, new_value, _mm256_castsi256_ps(m)); }
static inline vi blend_i(vm m, vi old_value, vi new_value) { return _mm256_blendv_epi8(old_value, new_value, m); }
static inline vi count_lanes(vm m, vi counts) { return _mm256_sub_epi32(counts, m); }
// The sum of the lanes.
static inline int32_t vi_sum(vi a) {
  const __m128i h = _mm_add_epi32(_mm256_castsi256_si128(a), _mm256_extracti128_si256(a, 1));
  const __m128i s = _mm_add_epi32(h, _mm_shuffle_epi32(h, _MM_SHUFFLE(1, 0, 3, 2)));
  return _mm_cvtsi128_si32(_mm_add_epi32(s, _mm_shuffle_epi32(s, _MM_SHUFFLE(2, 3, 0, 1))));
}
// Lanes where a >= 0.
static inline vm m_nonneg(vi a) { return _mm256_cmpgt_epi32(a, _mm256_set1_epi32(-1)); }
// Lane I of a four-lane vector in every lane (the block walk keeps its three edges in one).
template <int I> static inline vi vi_splat_lane(__m128i a) {
  if constexpr (I == 0) return _mm256_broadcastd_epi32(a);
  else return _mm256_broadcastd_epi32(_mm_shuffle_epi32(a, _MM_SHUFFLE(I, I, I, I)));
}

static inline vf load_f(const float* p) { return _mm256_load_ps(p); }
static inline void store_f(float* p, vf a) { _mm256_store_ps(p, a); }
static inline vi load_i(const uint32_t* p) { return _mm256_load_si256(reinterpret_cast<const __m256i*>(p)); }
static inline void store_i(uint32_t* p, vi a) { _mm256_store_si256(reinterpret_cast<__m256i*>(p), a); }

#include "isa_doubles4.inl"  // vd, kDLanes = 4

// Non-temporal stores: for tiles that only get cleared, no read-for-ownership of the lines.
static inline void stream_i(uint32_t* p, vi a) { _mm256_stream_si256(reinterpret_cast<__m256i*>(p), a); }
static inline void stream_f(float* p, vf a) { _mm256_stream_ps(p, a); }

// Only active lanes load (the others would touch random texels); inactive lanes read as 0.
static inline vi gather_i(const uint32_t* base, vi idx, vm active) {
  return _mm256_mask_i32gather_epi32(_mm256_setzero_si256(), reinterpret_cast<const int*>(base), idx, active, 4);
}

// Pixel blocks for small triangles: 4 x 2 (two 16-byte rows per register), at any pixel (unaligned).
// The kernel's block walk takes NarrowBlock or WideBlock by the box's size (walk_blocks); here both
// are this one. Always inlined: as members of a class GCC 12 called the depth block's load and
// store out of line in the draw loops (callgrind, Fillrate/avx2/px:10's raster 303M -> 337M
// instructions).
struct Block4x2 {
  static constexpr int kW = 4, kH = 2;
  static inline __attribute__((always_inline)) vi lane_dx() { return _mm256_setr_epi32(0, 1, 2, 3, 0, 1, 2, 3); }
  static inline __attribute__((always_inline)) vi lane_dy() { return _mm256_setr_epi32(0, 0, 0, 0, 1, 1, 1, 1); }
  static inline __attribute__((always_inline)) vi load_i(const uint32_t* p, std::ptrdiff_t stride) {
    return _mm256_set_m128i(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + stride)), _mm_loadu_si128(reinterpret_cast<const __m128i*>(p)));
  }
  static inline __attribute__((always_inline)) vf load_f(const float* p, std::ptrdiff_t stride) { return _mm256_set_m128(_mm_loadu_ps(p + stride), _mm_loadu_ps(p)); }
  static inline __attribute__((always_inline)) void store_i(uint32_t* p, std::ptrdiff_t stride, vi a) {
    _mm_storeu_si128(reinterpret_cast<__m128i*>(p), _mm256_castsi256_si128(a));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(p + stride), _mm256_extracti128_si256(a, 1));
  }
  static inline __attribute__((always_inline)) void store_f(float* p, std::ptrdiff_t stride, vf a) {
    _mm_storeu_ps(p, _mm256_castps256_ps128(a));
    _mm_storeu_ps(p + stride, _mm256_extractf128_ps(a, 1));
  }
  // Stores of the lanes in m only (deferred shading's fragment values): a load, blend and store.
  // vmaskmovps stores measured faster on an earlier VM (Stage/raster/sphere/avx2 11.0 -> 10.2 ms,
  // quads-64 36.2 -> 33.3, commit 2ba9ee1 of 2026-12-13), but on session 13's (AMD family 25 model
  // 17, Zen 4) each takes several cycles: Stage/raster/sphere/avx2 13.05 -> 9.72 ms with the blend,
  // bunny 3.15 -> 2.36, spot-1080p's frame 2.04 -> 1.64 (one thread, 5 interleaved rounds).
  static inline __attribute__((always_inline)) void store_f_masked(float* p, std::ptrdiff_t stride, vm m, vf a) { store_f(p, stride, blend_f(m, load_f(p, stride), a)); }
};
using NarrowBlock = Block4x2;
using WideBlock = Block4x2;

}  // namespace tr::avx2
