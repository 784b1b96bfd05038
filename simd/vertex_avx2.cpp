// The vertex stage's position and normal loops eight vertices at a time, for CPUs with AVX2 (the
// avx2 and avx512 backends choose them). They are pipeline/vertex_stage.cpp's SSE2 loops on 256-bit
// registers: every lane does the same IEEE operations in the same order (no FMA, -ffp-contract=off),
// and cvtps2dq rounds to nearest even as lrint does, so the results are the same bits
// (tests/test_front_end.cpp checks every lane against the per-vertex definition).
#include <immintrin.h>

#include <climits>
#include <cstddef>

#include "pipeline/vertex_stage.h"

#ifndef __AVX2__
#error "vertex_avx2.cpp needs -mavx2"
#endif

namespace tr::avx2 {
namespace {

// Eight packed glm::vec3 (96 bytes) into x, y and z lanes: each 128-bit half holds four of them as
// the SSE2 loop loads them (a = x0 y0 z0 x1, b = y1 z1 x2 y2, c = z2 x3 y3 z3), and the shuffles,
// which work within halves, sort both halves at once.
inline void load_xyz8(const float* src, __m256& x, __m256& y, __m256& z) {
  const __m256 a = _mm256_loadu2_m128(src + 12, src), b = _mm256_loadu2_m128(src + 16, src + 4), c = _mm256_loadu2_m128(src + 20, src + 8);
  x = _mm256_shuffle_ps(a, _mm256_shuffle_ps(b, c, _MM_SHUFFLE(1, 1, 2, 2)), _MM_SHUFFLE(2, 0, 3, 0));
  y = _mm256_shuffle_ps(_mm256_shuffle_ps(a, b, _MM_SHUFFLE(0, 0, 1, 1)), _mm256_shuffle_ps(b, c, _MM_SHUFFLE(2, 2, 3, 3)), _MM_SHUFFLE(2, 0, 2, 0));
  z = _mm256_shuffle_ps(_mm256_shuffle_ps(a, b, _MM_SHUFFLE(1, 1, 2, 2)), _mm256_shuffle_ps(c, c, _MM_SHUFFLE(3, 3, 0, 0)), _MM_SHUFFLE(2, 0, 2, 0));
}

// Four registers of eight lanes into eight records of four floats (record k = r0[k], r1[k], r2[k],
// r3[k]), two per register: out[i] holds records 2i and 2i + 1.
inline void transpose_records(__m256 r0, __m256 r1, __m256 r2, __m256 r3, __m256 out[4]) {
  const __m256 t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpackhi_ps(r0, r1);
  const __m256 t2 = _mm256_unpacklo_ps(r2, r3), t3 = _mm256_unpackhi_ps(r2, r3);
  const __m256 v0 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0)), v1 = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
  const __m256 v2 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0)), v3 = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
  out[0] = _mm256_permute2f128_ps(v0, v1, 0x20);
  out[1] = _mm256_permute2f128_ps(v2, v3, 0x20);
  out[2] = _mm256_permute2f128_ps(v0, v1, 0x31);
  out[3] = _mm256_permute2f128_ps(v2, v3, 0x31);
}

inline __m256 lt(__m256 a, __m256 b) { return _mm256_cmp_ps(a, b, _CMP_LT_OS); }  // as _mm_cmplt_ps

}  // namespace

std::size_t vertex_positions(const Mesh& mesh, const VertexStageParams& p, std::size_t begin, std::size_t end, VertexBuffer& out) {
  const glm::mat4& mm = p.xf.mvp;
  __m256 m[4][4];
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) m[c][r] = _mm256_set1_ps(mm[c][r]);
  const __m256 zero = _mm256_setzero_ps(), half = _mm256_set1_ps(0.5f), one = _mm256_set1_ps(1.0f);
  const __m256 gx = _mm256_set1_ps(p.guard.gx), gy = _mm256_set1_ps(p.guard.gy);
  const __m256 width = _mm256_set1_ps(static_cast<float>(p.viewport.width)), height = _mm256_set1_ps(static_cast<float>(p.viewport.height));
  const __m256 limit = _mm256_set1_ps(kMaxProjectedPixels), subpixel = _mm256_set1_ps(static_cast<float>(kSubpixelOne));
  const __m256 abs_mask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fffffff));
  const __m256i invalid = _mm256_set1_epi32(static_cast<int>(kVertexInvalid)), clip_bits = _mm256_set1_epi32(static_cast<int>(kOutClip));
  const __m256i int_min = _mm256_set1_epi32(INT32_MIN), all = _mm256_set1_epi32(-1);
  auto bit = [](__m256 cond, uint32_t b) { return _mm256_and_si256(_mm256_castps_si256(cond), _mm256_set1_epi32(static_cast<int>(b))); };
  const float* src = reinterpret_cast<const float*>(mesh.positions.data());

  std::size_t v = begin;
  for (; v + 8 <= end; v += 8) {
    __m256 x, y, z;
    load_xyz8(src + 3 * v, x, y, z);
    __m256 k[4];
    for (int r = 0; r < 4; ++r) {
      k[r] = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(m[0][r], x), _mm256_mul_ps(m[1][r], y)), _mm256_add_ps(_mm256_mul_ps(m[2][r], z), m[3][r]));
    }
    const __m256 cx = k[0], cy = k[1], cz = k[2], cw = k[3];
    const __m256 finite = _mm256_cmp_ps(
        _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(cx, zero), _mm256_mul_ps(cy, zero)), _mm256_mul_ps(cz, zero)), _mm256_mul_ps(cw, zero)), zero,
        _CMP_EQ_OQ);
    const __m256 gw = _mm256_mul_ps(gx, cw), hw = _mm256_mul_ps(gy, cw);
    __m256i code = _mm256_or_si256(_mm256_or_si256(bit(lt(_mm256_add_ps(cx, cw), zero), kOutLeft), bit(lt(_mm256_sub_ps(cw, cx), zero), kOutRight)),
                                   _mm256_or_si256(bit(lt(_mm256_add_ps(cy, cw), zero), kOutBottom), bit(lt(_mm256_sub_ps(cw, cy), zero), kOutTop)));
    code = _mm256_or_si256(code, _mm256_or_si256(bit(lt(_mm256_add_ps(cz, cw), zero), kOutNear), bit(lt(_mm256_sub_ps(cw, cz), zero), kOutFar)));
    code = _mm256_or_si256(code, _mm256_or_si256(bit(lt(_mm256_add_ps(cx, gw), zero), kOutGuardLeft), bit(lt(_mm256_sub_ps(gw, cx), zero), kOutGuardRight)));
    code = _mm256_or_si256(code, _mm256_or_si256(bit(lt(_mm256_add_ps(cy, hw), zero), kOutGuardBottom), bit(lt(_mm256_sub_ps(hw, cy), zero), kOutGuardTop)));

    // project_vertex, lane by lane.
    const __m256 inv_w = _mm256_div_ps(one, cw);
    const __m256 nx = _mm256_mul_ps(cx, inv_w), ny = _mm256_mul_ps(cy, inv_w), nz = _mm256_mul_ps(cz, inv_w);
    const __m256 sx = _mm256_mul_ps(_mm256_add_ps(_mm256_mul_ps(nx, half), half), width);
    const __m256 sy = _mm256_mul_ps(_mm256_sub_ps(half, _mm256_mul_ps(ny, half)), height);
    const __m256 in_range = _mm256_and_ps(lt(_mm256_and_ps(sx, abs_mask), limit), lt(_mm256_and_ps(sy, abs_mask), limit));
    const __m256i in_range_i = _mm256_castps_si256(in_range);
    const __m256i ix = _mm256_or_si256(_mm256_and_si256(in_range_i, _mm256_cvtps_epi32(_mm256_mul_ps(sx, subpixel))), _mm256_andnot_si256(in_range_i, int_min));
    const __m256i iy = _mm256_or_si256(_mm256_and_si256(in_range_i, _mm256_cvtps_epi32(_mm256_mul_ps(sy, subpixel))), _mm256_andnot_si256(in_range_i, int_min));
    const __m256 depth = p.perspective ? inv_w : _mm256_sub_ps(one, _mm256_add_ps(_mm256_mul_ps(nz, half), half));
    const __m256 w_out = p.perspective ? inv_w : one;

    // Invalid: not finite, or unclipped but projected out of range.
    const __m256i unclipped = _mm256_cmpeq_epi32(_mm256_and_si256(code, clip_bits), _mm256_setzero_si256());
    const __m256i bad = _mm256_or_si256(_mm256_andnot_si256(_mm256_castps_si256(finite), all), _mm256_andnot_si256(in_range_i, unclipped));
    code = _mm256_or_si256(_mm256_and_si256(bad, invalid), _mm256_andnot_si256(bad, code));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out.outcode.data() + v), code);

    // ProjectedVertex is {x, y, depth, inv_w}: two records per register after the transpose.
    __m256 rec[4];
    transpose_records(_mm256_castsi256_ps(ix), _mm256_castsi256_ps(iy), depth, w_out, rec);
    float* dst = reinterpret_cast<float*>(out.screen.data() + v);
    for (int i = 0; i < 4; ++i) _mm256_storeu_ps(dst + 8 * i, rec[i]);
  }
  return v;
}

std::size_t vertex_normals(const Mesh& mesh, const VertexStageParams& p, std::size_t begin, std::size_t end, VertexBuffer& out) {
  const glm::mat3& nm = p.xf.normal;
  __m256 m[3][3];
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) m[c][r] = _mm256_set1_ps(nm[c][r]);
  const float* src = reinterpret_cast<const float*>(mesh.normals.data());
  const std::size_t stride = static_cast<std::size_t>(out.var_count);
  float* var = out.var.data() + p.layout.normal;
  std::size_t v = begin;
  for (; v + 8 <= end; v += 8) {
    __m256 x, y, z;
    load_xyz8(src + 3 * v, x, y, z);
    const __m256 r0 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(m[0][0], x), _mm256_mul_ps(m[1][0], y)), _mm256_mul_ps(m[2][0], z));
    const __m256 r1 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(m[0][1], x), _mm256_mul_ps(m[1][1], y)), _mm256_mul_ps(m[2][1], z));
    const __m256 r2 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(m[0][2], x), _mm256_mul_ps(m[1][2], y)), _mm256_mul_ps(m[2][2], z));
    __m256 rec[4];  // one normal (and a spare lane) per 128-bit half
    transpose_records(r0, r1, r2, _mm256_setzero_ps(), rec);
    for (int i = 0; i < 4; ++i) {
      const __m128 lo = _mm256_castps256_ps128(rec[i]), hi = _mm256_extractf128_ps(rec[i], 1);
      float* d0 = var + (v + 2 * static_cast<std::size_t>(i)) * stride;
      float* d1 = d0 + stride;
      _mm_storel_pi(reinterpret_cast<__m64*>(d0), lo);
      _mm_store_ss(d0 + 2, _mm_movehl_ps(lo, lo));
      _mm_storel_pi(reinterpret_cast<__m64*>(d1), hi);
      _mm_store_ss(d1 + 2, _mm_movehl_ps(hi, hi));
    }
  }
  return v;
}

}  // namespace tr::avx2
