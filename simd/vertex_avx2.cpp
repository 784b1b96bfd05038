// The vertex stage's position and normal loops eight vertices at a time, for CPUs with AVX2 (the
// avx2 and avx512 backends choose them): core/pipeline/vertex_loops.inl on 256-bit registers, the
// same source and operations as the SSE2 loops of vertex_stage.cpp, so the same bits
// (tests/test_front_end.cpp checks every lane of both against the per-vertex definition).
#include <immintrin.h>

#include <climits>
#include <cstddef>

#include "pipeline/vertex_stage.h"

#ifndef __AVX2__
#error "vertex_avx2.cpp needs -mavx2"
#endif

namespace tr::avx2 {
namespace {

struct Avx2 {
  static constexpr std::size_t kLanes = 8;
  using F = __m256;
  using I = __m256i;
  static F set1(float a) { return _mm256_set1_ps(a); }
  static F zero() { return _mm256_setzero_ps(); }
  static F add(F a, F b) { return _mm256_add_ps(a, b); }
  static F sub(F a, F b) { return _mm256_sub_ps(a, b); }
  static F mul(F a, F b) { return _mm256_mul_ps(a, b); }
  static F div(F a, F b) { return _mm256_div_ps(a, b); }
  static F lt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LT_OS); }  // as _mm_cmplt_ps
  static F eq(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_EQ_OQ); }  // as _mm_cmpeq_ps
  static F and_f(F a, F b) { return _mm256_and_ps(a, b); }
  static I set1_i(int a) { return _mm256_set1_epi32(a); }
  static I and_i(I a, I b) { return _mm256_and_si256(a, b); }
  static I or_i(I a, I b) { return _mm256_or_si256(a, b); }
  static I andnot_i(I a, I b) { return _mm256_andnot_si256(a, b); }
  static I eq_i(I a, I b) { return _mm256_cmpeq_epi32(a, b); }
  static I as_i(F a) { return _mm256_castps_si256(a); }
  static F as_f(I a) { return _mm256_castsi256_ps(a); }
  static I round_i(F a) { return _mm256_cvtps_epi32(a); }
  static void store_i(uint32_t* p, I a) { _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), a); }

  // Eight packed glm::vec3 (96 bytes): each 128-bit half holds four of them as the SSE2 loop loads
  // them (a = x0 y0 z0 x1, b = y1 z1 x2 y2, c = z2 x3 y3 z3), and the shuffles, which work within
  // halves, sort both halves at once.
  static void load_xyz(const float* src, F& x, F& y, F& z) {
    const F a = _mm256_loadu2_m128(src + 12, src), b = _mm256_loadu2_m128(src + 16, src + 4), c = _mm256_loadu2_m128(src + 20, src + 8);
    x = _mm256_shuffle_ps(a, _mm256_shuffle_ps(b, c, _MM_SHUFFLE(1, 1, 2, 2)), _MM_SHUFFLE(2, 0, 3, 0));
    y = _mm256_shuffle_ps(_mm256_shuffle_ps(a, b, _MM_SHUFFLE(0, 0, 1, 1)), _mm256_shuffle_ps(b, c, _MM_SHUFFLE(2, 2, 3, 3)), _MM_SHUFFLE(2, 0, 2, 0));
    z = _mm256_shuffle_ps(_mm256_shuffle_ps(a, b, _MM_SHUFFLE(1, 1, 2, 2)), _mm256_shuffle_ps(c, c, _MM_SHUFFLE(3, 3, 0, 0)), _MM_SHUFFLE(2, 0, 2, 0));
  }

  // Four registers of eight lanes into eight records of four floats (record k = r0[k], r1[k],
  // r2[k], r3[k]), two per register: out[i] holds records 2i and 2i + 1.
  static void transpose(F r0, F r1, F r2, F r3, F out[4]) {
    const F t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpackhi_ps(r0, r1);
    const F t2 = _mm256_unpacklo_ps(r2, r3), t3 = _mm256_unpackhi_ps(r2, r3);
    const F v0 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0)), v1 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
    const F v2 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0)), v3 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
    out[0] = _mm256_permute2f128_ps(v0, v1, 0x20);
    out[1] = _mm256_permute2f128_ps(v2, v3, 0x20);
    out[2] = _mm256_permute2f128_ps(v0, v1, 0x31);
    out[3] = _mm256_permute2f128_ps(v2, v3, 0x31);
  }
  static void store_screen(ProjectedVertex* dst, F r0, F r1, F r2, F r3) {
    F rec[4];
    transpose(r0, r1, r2, r3, rec);
    float* d = reinterpret_cast<float*>(dst);
    for (int i = 0; i < 4; ++i) _mm256_storeu_ps(d + 8 * i, rec[i]);
  }
  static void store_normal(float* dst, std::size_t stride, F x, F y, F z) {
    F rec[4];  // one normal (and a spare lane) per 128-bit half
    transpose(x, y, z, _mm256_setzero_ps(), rec);
    for (std::size_t i = 0; i < 4; ++i) {
      const __m128 lo = _mm256_castps256_ps128(rec[i]), hi = _mm256_extractf128_ps(rec[i], 1);
      float* d0 = dst + 2 * i * stride;
      float* d1 = d0 + stride;
      _mm_storel_pi(reinterpret_cast<__m64*>(d0), lo);
      _mm_store_ss(d0 + 2, _mm_movehl_ps(lo, lo));
      _mm_storel_pi(reinterpret_cast<__m64*>(d1), hi);
      _mm_store_ss(d1 + 2, _mm_movehl_ps(hi, hi));
    }
  }
};

#include "pipeline/vertex_loops.inl"

}  // namespace

std::size_t vertex_positions(const Mesh& mesh, const VertexStageParams& p, std::size_t begin, std::size_t end, VertexBuffer& out) {
  return position_loop<Avx2>(mesh, p, begin, end, out);
}

std::size_t vertex_normals(const Mesh& mesh, const VertexStageParams& p, std::size_t begin, std::size_t end, VertexBuffer& out) {
  return normal_loop<Avx2>(mesh, p, begin, end, out);
}

}  // namespace tr::avx2
