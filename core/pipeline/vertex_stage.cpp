#include "pipeline/vertex_stage.h"

#include <emmintrin.h>  // SSE2 is part of x86-64: the loops below need no dispatch
#include <xmmintrin.h>

#include <climits>

#include "pipeline/shade_scalar.h"

namespace tr {

namespace {

// Four packed glm::vec3 (48 bytes) into x, y and z lanes. The three loads hold
// a = x0 y0 z0 x1, b = y1 z1 x2 y2, c = z2 x3 y3 z3.
inline void load_xyz4(const float* src, __m128& x, __m128& y, __m128& z) {
  const __m128 a = _mm_loadu_ps(src), b = _mm_loadu_ps(src + 4), c = _mm_loadu_ps(src + 8);
  x = _mm_shuffle_ps(a, _mm_shuffle_ps(b, c, _MM_SHUFFLE(1, 1, 2, 2)), _MM_SHUFFLE(2, 0, 3, 0));
  y = _mm_shuffle_ps(_mm_shuffle_ps(a, b, _MM_SHUFFLE(0, 0, 1, 1)), _mm_shuffle_ps(b, c, _MM_SHUFFLE(2, 2, 3, 3)), _MM_SHUFFLE(2, 0, 2, 0));
  z = _mm_shuffle_ps(_mm_shuffle_ps(a, b, _MM_SHUFFLE(1, 1, 2, 2)), _mm_shuffle_ps(c, c, _MM_SHUFFLE(3, 3, 0, 0)), _MM_SHUFFLE(2, 0, 2, 0));
}

// Normals through the normal matrix, four at a time, as glm's mat3 * vec3 does them
// ((m0 x + m1 y) + m2 z per component). Returns the first vertex left for the scalar loop.
std::size_t normals_sse2(const Mesh& mesh, const VertexStageParams& p, std::size_t begin, std::size_t end, VertexBuffer& out) {
  const glm::mat3& nm = p.xf.normal;
  __m128 m[3][3];
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) m[c][r] = _mm_set1_ps(nm[c][r]);
  const float* src = reinterpret_cast<const float*>(mesh.normals.data());
  const std::size_t stride = static_cast<std::size_t>(out.var_count);
  float* var = out.var.data() + p.layout.normal;
  std::size_t v = begin;
  for (; v + 4 <= end; v += 4) {
    __m128 x, y, z;
    load_xyz4(src + 3 * v, x, y, z);
    __m128 r0 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(m[0][0], x), _mm_mul_ps(m[1][0], y)), _mm_mul_ps(m[2][0], z));
    __m128 r1 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(m[0][1], x), _mm_mul_ps(m[1][1], y)), _mm_mul_ps(m[2][1], z));
    __m128 r2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(m[0][2], x), _mm_mul_ps(m[1][2], y)), _mm_mul_ps(m[2][2], z));
    __m128 r3 = _mm_setzero_ps();
    _MM_TRANSPOSE4_PS(r0, r1, r2, r3);  // now one normal (and a spare lane) per register
    const __m128 n[4] = {r0, r1, r2, r3};
    for (int i = 0; i < 4; ++i) {
      float* dst = var + (v + static_cast<std::size_t>(i)) * stride;
      _mm_storel_pi(reinterpret_cast<__m64*>(dst), n[i]);
      _mm_store_ss(dst + 2, _mm_movehl_ps(n[i], n[i]));
    }
  }
  return v;
}

// The position loop four vertices at a time (SSE2 is part of x86-64, so no dispatch is needed).
// Every lane does exactly the scalar loop's IEEE operations in the same order (no FMA: the build
// has -ffp-contract=off and these are separate mul/add), and cvtps2dq rounds to nearest even as
// lrint does in the default rounding mode, so the outputs are the scalar loop's bits. Lanes the
// scalar loop would not project (clipped or invalid) get a screen position too; nothing reads it.
// Returns the first vertex left for the scalar loop.
std::size_t positions_sse2(const Mesh& mesh, const VertexStageParams& p, std::size_t begin, std::size_t end, VertexBuffer& out) {
  const glm::mat4& mm = p.xf.mvp;
  __m128 m[4][4];
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) m[c][r] = _mm_set1_ps(mm[c][r]);
  const __m128 zero = _mm_setzero_ps(), half = _mm_set1_ps(0.5f), one = _mm_set1_ps(1.0f);
  const __m128 gx = _mm_set1_ps(p.guard.gx), gy = _mm_set1_ps(p.guard.gy);
  const __m128 width = _mm_set1_ps(static_cast<float>(p.viewport.width)), height = _mm_set1_ps(static_cast<float>(p.viewport.height));
  const __m128 limit = _mm_set1_ps(kMaxProjectedPixels), subpixel = _mm_set1_ps(static_cast<float>(kSubpixelOne));
  const __m128 abs_mask = _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff));
  const __m128i invalid = _mm_set1_epi32(static_cast<int>(kVertexInvalid)), clip_bits = _mm_set1_epi32(static_cast<int>(kOutClip));
  const __m128i int_min = _mm_set1_epi32(INT32_MIN);
  auto bit = [](__m128 cond, uint32_t b) { return _mm_and_si128(_mm_castps_si128(cond), _mm_set1_epi32(static_cast<int>(b))); };
  const float* src = reinterpret_cast<const float*>(mesh.positions.data());
  static_assert(sizeof(glm::vec3) == 12, "positions are packed xyz");
  static_assert(sizeof(ProjectedVertex) == 16, "screen positions are four 32-bit words");

  std::size_t v = begin;
  for (; v + 4 <= end; v += 4) {
    __m128 x, y, z;
    load_xyz4(src + 3 * v, x, y, z);
    __m128 k[4];
    for (int r = 0; r < 4; ++r) {
      k[r] = _mm_add_ps(_mm_add_ps(_mm_mul_ps(m[0][r], x), _mm_mul_ps(m[1][r], y)), _mm_add_ps(_mm_mul_ps(m[2][r], z), m[3][r]));
    }
    const __m128 cx = k[0], cy = k[1], cz = k[2], cw = k[3];
    const __m128 finite = _mm_cmpeq_ps(_mm_add_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(cx, zero), _mm_mul_ps(cy, zero)), _mm_mul_ps(cz, zero)), _mm_mul_ps(cw, zero)), zero);
    const __m128 gw = _mm_mul_ps(gx, cw), hw = _mm_mul_ps(gy, cw);
    __m128i code = _mm_or_si128(_mm_or_si128(bit(_mm_cmplt_ps(_mm_add_ps(cx, cw), zero), kOutLeft), bit(_mm_cmplt_ps(_mm_sub_ps(cw, cx), zero), kOutRight)),
                                _mm_or_si128(bit(_mm_cmplt_ps(_mm_add_ps(cy, cw), zero), kOutBottom), bit(_mm_cmplt_ps(_mm_sub_ps(cw, cy), zero), kOutTop)));
    code = _mm_or_si128(code, _mm_or_si128(bit(_mm_cmplt_ps(_mm_add_ps(cz, cw), zero), kOutNear), bit(_mm_cmplt_ps(_mm_sub_ps(cw, cz), zero), kOutFar)));
    code = _mm_or_si128(code, _mm_or_si128(bit(_mm_cmplt_ps(_mm_add_ps(cx, gw), zero), kOutGuardLeft), bit(_mm_cmplt_ps(_mm_sub_ps(gw, cx), zero), kOutGuardRight)));
    code = _mm_or_si128(code, _mm_or_si128(bit(_mm_cmplt_ps(_mm_add_ps(cy, hw), zero), kOutGuardBottom), bit(_mm_cmplt_ps(_mm_sub_ps(hw, cy), zero), kOutGuardTop)));

    // project_vertex, lane by lane.
    const __m128 inv_w = _mm_div_ps(one, cw);
    const __m128 nx = _mm_mul_ps(cx, inv_w), ny = _mm_mul_ps(cy, inv_w), nz = _mm_mul_ps(cz, inv_w);
    const __m128 sx = _mm_mul_ps(_mm_add_ps(_mm_mul_ps(nx, half), half), width);
    const __m128 sy = _mm_mul_ps(_mm_sub_ps(half, _mm_mul_ps(ny, half)), height);
    const __m128 in_range = _mm_and_ps(_mm_cmplt_ps(_mm_and_ps(sx, abs_mask), limit), _mm_cmplt_ps(_mm_and_ps(sy, abs_mask), limit));
    const __m128i in_range_i = _mm_castps_si128(in_range);
    const __m128i ix = _mm_or_si128(_mm_and_si128(in_range_i, _mm_cvtps_epi32(_mm_mul_ps(sx, subpixel))), _mm_andnot_si128(in_range_i, int_min));
    const __m128i iy = _mm_or_si128(_mm_and_si128(in_range_i, _mm_cvtps_epi32(_mm_mul_ps(sy, subpixel))), _mm_andnot_si128(in_range_i, int_min));
    const __m128 depth = p.perspective ? inv_w : _mm_sub_ps(one, _mm_add_ps(_mm_mul_ps(nz, half), half));
    const __m128 w_out = p.perspective ? inv_w : one;

    // Invalid: not finite, or unclipped but projected out of range.
    const __m128i unclipped = _mm_cmpeq_epi32(_mm_and_si128(code, clip_bits), _mm_setzero_si128());
    const __m128i bad = _mm_or_si128(_mm_andnot_si128(_mm_castps_si128(finite), _mm_set1_epi32(-1)), _mm_andnot_si128(in_range_i, unclipped));
    code = _mm_or_si128(_mm_and_si128(bad, invalid), _mm_andnot_si128(bad, code));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out.outcode.data() + v), code);

    // ProjectedVertex is {x, y, depth, inv_w}: a 4x4 transpose gives four of them.
    __m128 r0 = _mm_castsi128_ps(ix), r1 = _mm_castsi128_ps(iy), r2 = depth, r3 = w_out;
    _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
    float* dst = reinterpret_cast<float*>(out.screen.data() + v);
    _mm_storeu_ps(dst, r0);
    _mm_storeu_ps(dst + 4, r1);
    _mm_storeu_ps(dst + 8, r2);
    _mm_storeu_ps(dst + 12, r3);
  }
  return v;
}

}  // namespace

void VertexBuffer::resize(std::size_t vertices, const VaryingLayout& layout) {
  outcode.resize(vertices);
  screen.resize(vertices);
  world.resize(layout.world_positions ? vertices : 0);
  var_count = layout.count;
  var.resize(vertices * static_cast<std::size_t>(layout.count));
}

void run_vertex_stage(const Mesh& mesh, const VertexStageParams& p, std::size_t begin, std::size_t end, VertexBuffer& out) {
  const VaryingLayout& L = p.layout;

  // Positions: clip space, outcode, snapped screen position. Written out rather than through
  // glm::mat4 * vec4 so the loop stays tight; the arithmetic is GLM's, term for term
  // ((m0 x + m1 y) + (m2 z + m3 w), with w = 1), so the results are the same bits.
  // Four at a time, then the last few one by one.
  const std::size_t sse2_from = p.wide.positions ? p.wide.positions(mesh, p, begin, end, out) : begin;
  const std::size_t scalar_from = positions_sse2(mesh, p, sse2_from, end, out);
  const glm::mat4& m = p.xf.mvp;
  const glm::vec3* pos = mesh.positions.data();
  for (std::size_t v = scalar_from; v < end; ++v) {
    const float x = pos[v].x, y = pos[v].y, z = pos[v].z;
    const glm::vec4 clip((m[0][0] * x + m[1][0] * y) + (m[2][0] * z + m[3][0]), (m[0][1] * x + m[1][1] * y) + (m[2][1] * z + m[3][1]),
                         (m[0][2] * x + m[1][2] * y) + (m[2][2] * z + m[3][2]), (m[0][3] * x + m[1][3] * y) + (m[2][3] * z + m[3][3]));
    // Any NaN or infinity makes this sum NaN, which compares unequal to 0.
    const bool finite = clip.x * 0.0f + clip.y * 0.0f + clip.z * 0.0f + clip.w * 0.0f == 0.0f;
    uint32_t code = kVertexInvalid;
    if (finite) {
      code = outcode(clip, p.guard);
      if ((code & kOutClip) == 0) {
        out.screen[v] = project_vertex(clip, p.viewport, p.perspective);
        if (!projection_in_range(out.screen[v])) code = kVertexInvalid;
      }
    }
    out.outcode[v] = code;
  }

  // Varyings, each kind in its own loop.
  const std::size_t stride = static_cast<std::size_t>(out.var_count);
  float* var = out.var.data();
  if (L.uv >= 0) {
    for (std::size_t v = begin; v < end; ++v) {
      var[v * stride + L.uv] = mesh.uvs[v].x;
      var[v * stride + L.uv + 1] = mesh.uvs[v].y;
    }
  }
  const bool need_world = L.world_positions || L.world >= 0 || (L.light >= 0 && p.point_lights);
  if (!need_world && L.normal < 0 && L.light < 0) return;
  // Phong without point lights (the canonical scenes) needs only the normals: four at a time.
  std::size_t per_vertex_from = begin;
  if (!need_world && L.light < 0) {
    const std::size_t normals_from = p.wide.normals ? p.wide.normals(mesh, p, begin, end, out) : begin;
    per_vertex_from = normals_sse2(mesh, p, normals_from, end, out);
  }
  for (std::size_t v = per_vertex_from; v < end; ++v) {
    glm::vec3 world(0.0f), normal(0.0f);
    if (need_world) world = glm::vec3(p.xf.model * glm::vec4(mesh.positions[v], 1.0f));
    if (L.world_positions) out.world[v] = world;
    if (L.normal >= 0 || L.light >= 0) normal = p.xf.normal * mesh.normals[v];
    float* vv = var + v * stride;
    if (L.normal >= 0) {
      vv[L.normal] = normal.x;
      vv[L.normal + 1] = normal.y;
      vv[L.normal + 2] = normal.z;
    }
    if (L.light >= 0) {  // Gouraud: the lighting factor per vertex, interpolated across the face
      const float n[3] = {normal.x, normal.y, normal.z}, w[3] = {world.x, world.y, world.z};
      ref::light_factor(*p.lighting, n, w, p.point_lights, vv + L.light);
    }
    if (L.world >= 0) {
      vv[L.world] = world.x;
      vv[L.world + 1] = world.y;
      vv[L.world + 2] = world.z;
    }
  }
}

}  // namespace tr
