#pragma once
// AVX-512 (F/BW/DQ/VL) mapping of the width-neutral vector vocabulary used by kernel.inl: 16 lanes,
// one 64-byte cache line of colour or depth per register, masks in k registers.
#include <immintrin.h>

#include <cstddef>
#include <cstdint>

#ifndef __AVX512F__
#error "isa_avx512.h needs -mavx512f"
#endif

namespace tr::avx512 {

inline constexpr int kLanes = 16;
using vf = __m512;
using vi = __m512i;
using vm = __mmask16;

static inline vf vf_set1(float a) { return _mm512_set1_ps(a); }
static inline vi vi_set1(int32_t a) { return _mm512_set1_epi32(a); }
static inline vi vi_lanes() { return _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15); }
static inline vf vf_add(vf a, vf b) { return _mm512_add_ps(a, b); }
static inline vf vf_sub(vf a, vf b) { return _mm512_sub_ps(a, b); }
static inline vf vf_mul(vf a, vf b) { return _mm512_mul_ps(a, b); }
static inline vf vf_div(vf a, vf b) { return _mm512_div_ps(a, b); }
static inline vf vf_sqrt(vf a) { return _mm512_sqrt_ps(a); }
static inline vf vf_max(vf a, vf b) { return _mm512_max_ps(a, b); }
static inline vf vf_min(vf a, vf b) { return _mm512_min_ps(a, b); }
static inline vf vf_floor(vf a) { return _mm512_roundscale_ps(a, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC); }
static inline vf vf_from_vi(vi a) { return _mm512_cvtepi32_ps(a); }
static inline vi vi_cvtt(vf a) { return _mm512_cvttps_epi32(a); }
static inline vi vi_add(vi a, vi b) { return _mm512_add_epi32(a, b); }
static inline vi vi_sub(vi a, vi b) { return _mm512_sub_epi32(a, b); }
static inline vi vi_mullo(vi a, vi b) { return _mm512_mullo_epi32(a, b); }
static inline vi vi_and(vi a, vi b) { return _mm512_and_si512(a, b); }
static inline vi vi_or(vi a, vi b) { return _mm512_or_si512(a, b); }
static inline vi vi_min(vi a, vi b) { return _mm512_min_epi32(a, b); }
static inline vi vi_max(vi a, vi b) { return _mm512_max_epi32(a, b); }
template <int N> static inline vi vi_sll(vi a) { return _mm512_slli_epi32(a, N); }
template <int N> static inline vi vi_srl(vi a) { return _mm512_srli_epi32(a, N); }

static inline vm m_gt_f(vf a, vf b) { return _mm512_cmp_ps_mask(a, b, _CMP_GT_OQ); }
static inline vm m_ge_i(vi a, vi b) { return _mm512_cmpge_epi32_mask(a, b); }
static inline vm m_lt_i(vi a, vi b) { return _mm512_cmplt_epi32_mask(a, b); }
static inline vm m_all() { return static_cast<vm>(0xFFFF); }  // every lane
static inline vm m_and(vm a, vm b) { return static_cast<vm>(a & b); }
static inline vm m_andnot(vm a, vm b) { return static_cast<vm>(~a & b); }  // b and not a
static inline vm m_eq_i(vi a, vi b) { return _mm512_cmpeq_epi32_mask(a, b); }
static inline unsigned m_bits(vm a) { return static_cast<unsigned>(a); }
// Lane i gets lane i - 1 of a, lane 0 gets 0.
static inline vi vi_lane_up(vi a) { return _mm512_alignr_epi32(a, _mm512_setzero_si512(), 15); }
static inline bool m_any(vm a) { return a != 0; }
static inline int m_count(vm a) { return __builtin_popcount(static_cast<unsigned>(a)); }
static inline vf blend_f(vm m, vf old_value, vf new_value) { return _mm512_mask_blend_ps(m, old_value, new_value); }
static inline vi blend_i(vm m, vi old_value, vi new_value) { return _mm512_mask_blend_epi32(m, old_value, new_value); }
static inline vi count_lanes(vm m, vi counts) { return _mm512_mask_add_epi32(counts, m, counts, _mm512_set1_epi32(1)); }
// The sum of the lanes.
static inline int32_t vi_sum(vi a) { return _mm512_reduce_add_epi32(a); }
// Lanes where a >= 0.
static inline vm m_nonneg(vi a) { return _mm512_cmpgt_epi32_mask(a, _mm512_set1_epi32(-1)); }
// Lane I of a four-lane vector in every lane (the block walk keeps its three edges in one).
template <int I> static inline vi vi_splat_lane(__m128i a) {
  if constexpr (I == 0) return _mm512_broadcastd_epi32(a);
  else return _mm512_broadcastd_epi32(_mm_shuffle_epi32(a, _MM_SHUFFLE(I, I, I, I)));
}

static inline vf load_f(const float* p) { return _mm512_load_ps(p); }
static inline void store_f(float* p, vf a) { _mm512_store_ps(p, a); }
static inline vi load_i(const uint32_t* p) { return _mm512_load_si512(p); }
static inline void store_i(uint32_t* p, vi a) { _mm512_store_si512(p, a); }

#include "isa_doubles4.inl"  // vd, kDLanes = 4, as with AVX2

// Non-temporal stores: for tiles that only get cleared, no read-for-ownership of the lines.
static inline void stream_i(uint32_t* p, vi a) { _mm512_stream_si512(reinterpret_cast<__m512i*>(p), a); }
static inline void stream_f(float* p, vf a) { _mm512_stream_ps(p, a); }

// Only active lanes load (the others would touch random texels); inactive lanes read as 0.
// A 16-lane gather costs about as much as 16 loads whatever the mask, so the few lanes of a small
// triangle's span are fetched one by one instead.
static inline vi gather_i(const uint32_t* base, vi idx, vm active) {
  if (__builtin_popcount(active) > 4) return _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), active, idx, base, 4);
  alignas(64) int32_t i[16];
  _mm512_store_si512(i, idx);
  vi out = _mm512_setzero_si512();
  for (unsigned bits = active; bits; bits &= bits - 1) {
    const int l = __builtin_ctz(bits);
    out = _mm512_mask_set1_epi32(out, static_cast<__mmask16>(1u << l), static_cast<int32_t>(base[i[l]]));
  }
  return out;
}

// Pixel blocks for small triangles, at any pixel (unaligned): 4 x 4 (four 16-byte rows per
// register) for narrow boxes, 8 x 2 (two 32-byte rows) for wider ones (the kernel's block walk
// chooses by the box's size, see walk_blocks). (Always inlined, see isa_avx2.h.)
struct Block4x4 {
  static constexpr int kW = 4, kH = 4;
  static inline __attribute__((always_inline)) vi lane_dx() { return _mm512_setr_epi32(0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3); }
  static inline __attribute__((always_inline)) vi lane_dy() { return _mm512_setr_epi32(0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3); }
  static inline __attribute__((always_inline)) vi load_i(const uint32_t* p, std::ptrdiff_t stride) {
    vi v = _mm512_castsi128_si512(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p)));
    v = _mm512_inserti32x4(v, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + stride)), 1);
    v = _mm512_inserti32x4(v, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 2 * stride)), 2);
    return _mm512_inserti32x4(v, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 3 * stride)), 3);
  }
  static inline __attribute__((always_inline)) vf load_f(const float* p, std::ptrdiff_t stride) {
    vf v = _mm512_castps128_ps512(_mm_loadu_ps(p));
    v = _mm512_insertf32x4(v, _mm_loadu_ps(p + stride), 1);
    v = _mm512_insertf32x4(v, _mm_loadu_ps(p + 2 * stride), 2);
    return _mm512_insertf32x4(v, _mm_loadu_ps(p + 3 * stride), 3);
  }
  static inline __attribute__((always_inline)) void store_i(uint32_t* p, std::ptrdiff_t stride, vi a) {
    _mm_storeu_si128(reinterpret_cast<__m128i*>(p), _mm512_castsi512_si128(a));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(p + stride), _mm512_extracti32x4_epi32(a, 1));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(p + 2 * stride), _mm512_extracti32x4_epi32(a, 2));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(p + 3 * stride), _mm512_extracti32x4_epi32(a, 3));
  }
  static inline __attribute__((always_inline)) void store_f(float* p, std::ptrdiff_t stride, vf a) {
    _mm_storeu_ps(p, _mm512_castps512_ps128(a));
    _mm_storeu_ps(p + stride, _mm512_extractf32x4_ps(a, 1));
    _mm_storeu_ps(p + 2 * stride, _mm512_extractf32x4_ps(a, 2));
    _mm_storeu_ps(p + 3 * stride, _mm512_extractf32x4_ps(a, 3));
  }
  // Stores of the lanes in m only (deferred shading's fragment values): one masked store per row,
  // which on Zen 4 measured 4-6% faster than a load, blend and store (avx2 is the other way round).
  static inline __attribute__((always_inline)) void store_f_masked(float* p, std::ptrdiff_t stride, vm m, vf a) {
    _mm_mask_storeu_ps(p, static_cast<__mmask8>(m & 0xf), _mm512_castps512_ps128(a));
    _mm_mask_storeu_ps(p + stride, static_cast<__mmask8>((m >> 4) & 0xf), _mm512_extractf32x4_ps(a, 1));
    _mm_mask_storeu_ps(p + 2 * stride, static_cast<__mmask8>((m >> 8) & 0xf), _mm512_extractf32x4_ps(a, 2));
    _mm_mask_storeu_ps(p + 3 * stride, static_cast<__mmask8>((m >> 12) & 0xf), _mm512_extractf32x4_ps(a, 3));
  }
};
struct Block8x2 {
  static constexpr int kW = 8, kH = 2;
  static inline __attribute__((always_inline)) vi lane_dx() { return _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 0, 1, 2, 3, 4, 5, 6, 7); }
  static inline __attribute__((always_inline)) vi lane_dy() { return _mm512_setr_epi32(0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1); }
  static inline __attribute__((always_inline)) vi load_i(const uint32_t* p, std::ptrdiff_t stride) {
    const vi v = _mm512_castsi256_si512(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)));
    return _mm512_inserti32x8(v, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + stride)), 1);
  }
  static inline __attribute__((always_inline)) vf load_f(const float* p, std::ptrdiff_t stride) {
    return _mm512_insertf32x8(_mm512_castps256_ps512(_mm256_loadu_ps(p)), _mm256_loadu_ps(p + stride), 1);
  }
  static inline __attribute__((always_inline)) void store_i(uint32_t* p, std::ptrdiff_t stride, vi a) {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), _mm512_castsi512_si256(a));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(p + stride), _mm512_extracti32x8_epi32(a, 1));
  }
  static inline __attribute__((always_inline)) void store_f(float* p, std::ptrdiff_t stride, vf a) {
    _mm256_storeu_ps(p, _mm512_castps512_ps256(a));
    _mm256_storeu_ps(p + stride, _mm512_extractf32x8_ps(a, 1));
  }
  static inline __attribute__((always_inline)) void store_f_masked(float* p, std::ptrdiff_t stride, vm m, vf a) {
    _mm256_mask_storeu_ps(p, static_cast<__mmask8>(m & 0xff), _mm512_castps512_ps256(a));
    _mm256_mask_storeu_ps(p + stride, static_cast<__mmask8>(m >> 8), _mm512_extractf32x8_ps(a, 1));
  }
};
using NarrowBlock = Block4x4;
using WideBlock = Block8x2;

}  // namespace tr::avx512
