#pragma once
// SSE4.1 mapping of the width-neutral vector vocabulary used by kernel.inl: 4 lanes.
#include <immintrin.h>

#include <cstddef>
#include <cstdint>

#ifndef __SSE4_1__
#error "isa_sse41.h needs -msse4.1"
#endif

namespace tr::sse41 {

inline constexpr int kLanes = 4;
using vf = __m128;
using vi = __m128i;
using vm = __m128i;  // lane mask: all ones or all zeros

static inline vf vf_set1(float a) { return _mm_set1_ps(a); }
static inline vi vi_set1(int32_t a) { return _mm_set1_epi32(a); }
static inline vi vi_lanes() { return _mm_setr_epi32(0, 1, 2, 3); }
static inline vf vf_add(vf a, vf b) { return _mm_add_ps(a, b); }
static inline vf vf_sub(vf a, vf b) { return _mm_sub_ps(a, b); }
static inline vf vf_mul(vf a, vf b) { return _mm_mul_ps(a, b); }
static inline vf vf_div(vf a, vf b) { return _mm_div_ps(a, b); }
static inline vf vf_sqrt(vf a) { return _mm_sqrt_ps(a); }
static inline vf vf_max(vf a, vf b) { return _mm_max_ps(a, b); }  // b when either is NaN
static inline vf vf_min(vf a, vf b) { return _mm_min_ps(a, b); }
static inline vf vf_floor(vf a) { return _mm_floor_ps(a); }
static inline vf vf_from_vi(vi a) { return _mm_cvtepi32_ps(a); }
static inline vi vi_cvtt(vf a) { return _mm_cvttps_epi32(a); }
static inline vi vi_add(vi a, vi b) { return _mm_add_epi32(a, b); }
static inline vi vi_sub(vi a, vi b) { return _mm_sub_epi32(a, b); }
static inline vi vi_mullo(vi a, vi b) { return _mm_mullo_epi32(a, b); }
static inline vi vi_and(vi a, vi b) { return _mm_and_si128(a, b); }
static inline vi vi_or(vi a, vi b) { return _mm_or_si128(a, b); }
static inline vi vi_min(vi a, vi b) { return _mm_min_epi32(a, b); }
static inline vi vi_max(vi a, vi b) { return _mm_max_epi32(a, b); }
template <int N> static inline vi vi_sll(vi a) { return _mm_slli_epi32(a, N); }
template <int N> static inline vi vi_srl(vi a) { return _mm_srli_epi32(a, N); }

static inline vm m_gt_f(vf a, vf b) { return _mm_castps_si128(_mm_cmpgt_ps(a, b)); }
static inline vm m_ge_i(vi a, vi b) { return _mm_xor_si128(_mm_cmpgt_epi32(b, a), _mm_set1_epi32(-1)); }
static inline vm m_lt_i(vi a, vi b) { return _mm_cmpgt_epi32(b, a); }
static inline vm m_all() { return _mm_set1_epi32(-1); }  // every lane
static inline vm m_and(vm a, vm b) { return _mm_and_si128(a, b); }
static inline vm m_andnot(vm a, vm b) { return _mm_andnot_si128(a, b); }  // b and not a
static inline vm m_eq_i(vi a, vi b) { return _mm_cmpeq_epi32(a, b); }
static inline unsigned m_bits(vm a) { return static_cast<unsigned>(_mm_movemask_ps(_mm_castsi128_ps(a))); }
// Lane i gets lane i - 1 of a, lane 0 gets 0.
static inline vi vi_lane_up(vi a) { return _mm_slli_si128(a, 4); }
static inline bool m_any(vm a) { return _mm_movemask_ps(_mm_castsi128_ps(a)) != 0; }
// SSE4.1 does not imply POPCNT (this unit is built without -mpopcnt), and __builtin_popcount was a
// call into libgcc, 10% of Stage/raster/bunny/sse41's instructions; the four mask bits index a
// table of counts packed in nibbles instead.
static inline int m_count(vm a) {
  return static_cast<int>((0x4332322132212110ull >> (4 * _mm_movemask_ps(_mm_castsi128_ps(a)))) & 15);
}
static inline vf blend_f(vm m, vf old_value, vf new_value) { return _mm_blendv_ps(old_value, new_value, _mm_castsi128_ps(m)); }
static inline vi blend_i(vm m, vi old_value, vi new_value) {
  return _mm_castps_si128(_mm_blendv_ps(_mm_castsi128_ps(old_value), _mm_castsi128_ps(new_value), _mm_castsi128_ps(m)));
}
static inline vi count_lanes(vm m, vi counts) { return _mm_sub_epi32(counts, m); }  // +1 where set
// The sum of the lanes.
static inline int32_t vi_sum(vi a) {
  const __m128i s = _mm_add_epi32(a, _mm_shuffle_epi32(a, _MM_SHUFFLE(1, 0, 3, 2)));
  return _mm_cvtsi128_si32(_mm_add_epi32(s, _mm_shuffle_epi32(s, _MM_SHUFFLE(2, 3, 0, 1))));
}
// Lanes where a >= 0.
static inline vm m_nonneg(vi a) { return _mm_cmpgt_epi32(a, _mm_set1_epi32(-1)); }
// Lane I of a four-lane vector in every lane (the block walk keeps its three edges in one).
template <int I> static inline vi vi_splat_lane(__m128i a) { return _mm_shuffle_epi32(a, _MM_SHUFFLE(I, I, I, I)); }

static inline vf load_f(const float* p) { return _mm_load_ps(p); }
static inline void store_f(float* p, vf a) { _mm_store_ps(p, a); }
static inline vi load_i(const uint32_t* p) { return _mm_load_si128(reinterpret_cast<const __m128i*>(p)); }
static inline void store_i(uint32_t* p, vi a) { _mm_store_si128(reinterpret_cast<__m128i*>(p), a); }

// Doubles, for the rows' spans by exact division (kernel.inl, row_spans): kDLanes rows at a time.
inline constexpr int kDLanes = 2;
using vd = __m128d;
static inline vd vd_set1(double a) { return _mm_set1_pd(a); }
static inline vd vd_lanes() { return _mm_setr_pd(0.0, 1.0); }
static inline vd vd_add(vd a, vd b) { return _mm_add_pd(a, b); }
static inline vd vd_mul(vd a, vd b) { return _mm_mul_pd(a, b); }
static inline vd vd_div(vd a, vd b) { return _mm_div_pd(a, b); }
static inline vd vd_ceil(vd a) { return _mm_round_pd(a, _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC); }
static inline vd vd_min(vd a, vd b) { return _mm_min_pd(a, b); }
static inline vd vd_max(vd a, vd b) { return _mm_max_pd(a, b); }
// a < b ? x : y, lane by lane.
static inline vd vd_select_lt(vd a, vd b, vd x, vd y) { return _mm_blendv_pd(y, x, _mm_cmplt_pd(a, b)); }
// The lanes (whole numbers within int32) stored as kDLanes int32.
static inline void store_vd_i32(int32_t* p, vd a) { _mm_storel_epi64(reinterpret_cast<__m128i*>(p), _mm_cvtpd_epi32(a)); }

// Non-temporal stores: for tiles that only get cleared, no read-for-ownership of the lines.
static inline void stream_i(uint32_t* p, vi a) { _mm_stream_si128(reinterpret_cast<__m128i*>(p), a); }
static inline void stream_f(float* p, vf a) { _mm_stream_ps(p, a); }

// No gather in SSE: scalar loads of the active lanes (inactive lanes read as 0). Lanes outside the
// triangle hold extrapolated coordinates that would touch random texels, so they are not loaded.
static inline vi gather_i(const uint32_t* base, vi idx, vm active) {
  alignas(16) int32_t i[4], out[4] = {0, 0, 0, 0};
  _mm_store_si128(reinterpret_cast<__m128i*>(i), idx);
  const int bits = _mm_movemask_ps(_mm_castsi128_ps(active));
  for (int l = 0; l < 4; ++l)
    if (bits & (1 << l)) out[l] = static_cast<int32_t>(base[i[l]]);
  return _mm_load_si128(reinterpret_cast<const __m128i*>(out));
}

// Pixel blocks for small triangles: 4 x 1 here, at any pixel (unaligned). The kernel's block walk
// takes NarrowBlock or WideBlock by the box's size (walk_blocks); here both are this one. (Always
// inlined, see isa_avx2.h.)
struct Block4x1 {
  static constexpr int kW = 4, kH = 1;
  static inline __attribute__((always_inline)) vi lane_dx() { return _mm_setr_epi32(0, 1, 2, 3); }
  static inline __attribute__((always_inline)) vi lane_dy() { return _mm_setzero_si128(); }
  static inline __attribute__((always_inline)) vi load_i(const uint32_t* p, std::ptrdiff_t) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(p)); }
  static inline __attribute__((always_inline)) vf load_f(const float* p, std::ptrdiff_t) { return _mm_loadu_ps(p); }
  static inline __attribute__((always_inline)) void store_i(uint32_t* p, std::ptrdiff_t, vi a) { _mm_storeu_si128(reinterpret_cast<__m128i*>(p), a); }
  static inline __attribute__((always_inline)) void store_f(float* p, std::ptrdiff_t, vf a) { _mm_storeu_ps(p, a); }
  // Stores of the lanes in m only (deferred shading's fragment values), as a load, blend and store.
  static inline __attribute__((always_inline)) void store_f_masked(float* p, std::ptrdiff_t stride, vm m, vf a) { store_f(p, stride, blend_f(m, load_f(p, stride), a)); }
};
using NarrowBlock = Block4x1;
using WideBlock = Block4x1;

}  // namespace tr::sse41
