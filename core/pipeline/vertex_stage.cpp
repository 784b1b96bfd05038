#include "pipeline/vertex_stage.h"

#include <emmintrin.h>  // SSE2 is part of x86-64: the loops below need no dispatch
#include <xmmintrin.h>

#include <climits>
#include <cstddef>

#include "pipeline/shade_scalar.h"

namespace tr {

namespace {

// SSE2 operations for vertex_loops.inl: four vertices a step (SSE2 is part of x86-64, so no
// dispatch is needed).
struct Sse2 {
  static constexpr std::size_t kLanes = 4;
  using F = __m128;
  using I = __m128i;
  static F set1(float a) { return _mm_set1_ps(a); }
  static F zero() { return _mm_setzero_ps(); }
  static F add(F a, F b) { return _mm_add_ps(a, b); }
  static F sub(F a, F b) { return _mm_sub_ps(a, b); }
  static F mul(F a, F b) { return _mm_mul_ps(a, b); }
  static F div(F a, F b) { return _mm_div_ps(a, b); }
  static F lt(F a, F b) { return _mm_cmplt_ps(a, b); }
  static F eq(F a, F b) { return _mm_cmpeq_ps(a, b); }
  static F and_f(F a, F b) { return _mm_and_ps(a, b); }
  static I set1_i(int a) { return _mm_set1_epi32(a); }
  static I and_i(I a, I b) { return _mm_and_si128(a, b); }
  static I or_i(I a, I b) { return _mm_or_si128(a, b); }
  static I andnot_i(I a, I b) { return _mm_andnot_si128(a, b); }
  static I eq_i(I a, I b) { return _mm_cmpeq_epi32(a, b); }
  static I as_i(F a) { return _mm_castps_si128(a); }
  static F as_f(I a) { return _mm_castsi128_ps(a); }
  static I round_i(F a) { return _mm_cvtps_epi32(a); }
  static void store_i(uint32_t* p, I a) { _mm_storeu_si128(reinterpret_cast<__m128i*>(p), a); }

  // Four packed glm::vec3 (48 bytes): the three loads hold a = x0 y0 z0 x1, b = y1 z1 x2 y2,
  // c = z2 x3 y3 z3.
  static void load_xyz(const float* src, F& x, F& y, F& z) {
    const F a = _mm_loadu_ps(src), b = _mm_loadu_ps(src + 4), c = _mm_loadu_ps(src + 8);
    x = _mm_shuffle_ps(a, _mm_shuffle_ps(b, c, _MM_SHUFFLE(1, 1, 2, 2)), _MM_SHUFFLE(2, 0, 3, 0));
    y = _mm_shuffle_ps(_mm_shuffle_ps(a, b, _MM_SHUFFLE(0, 0, 1, 1)), _mm_shuffle_ps(b, c, _MM_SHUFFLE(2, 2, 3, 3)), _MM_SHUFFLE(2, 0, 2, 0));
    z = _mm_shuffle_ps(_mm_shuffle_ps(a, b, _MM_SHUFFLE(1, 1, 2, 2)), _mm_shuffle_ps(c, c, _MM_SHUFFLE(3, 3, 0, 0)), _MM_SHUFFLE(2, 0, 2, 0));
  }
  // A 4x4 transpose gives the four {x, y, depth, inv_w} records.
  static void store_screen(ProjectedVertex* dst, F r0, F r1, F r2, F r3) {
    _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
    float* d = reinterpret_cast<float*>(dst);
    _mm_storeu_ps(d, r0);
    _mm_storeu_ps(d + 4, r1);
    _mm_storeu_ps(d + 8, r2);
    _mm_storeu_ps(d + 12, r3);
  }
  static void store_normal(float* dst, std::size_t stride, F x, F y, F z) {
    F w = _mm_setzero_ps();
    _MM_TRANSPOSE4_PS(x, y, z, w);  // now one normal (and a spare lane) per register
    const F n[4] = {x, y, z, w};
    for (std::size_t i = 0; i < 4; ++i) {
      _mm_storel_pi(reinterpret_cast<__m64*>(dst + i * stride), n[i]);
      _mm_store_ss(dst + i * stride + 2, _mm_movehl_ps(n[i], n[i]));
    }
  }
};

#include "pipeline/vertex_loops.inl"

}  // namespace

void VertexBuffer::resize(std::size_t vertices, const VaryingLayout& layout) {
  outcode.resize(vertices + 1);
  outcode[vertices] = kVertexInvalid;
  screen.resize(vertices + 1);
  world.resize(layout.world_positions ? vertices : 0);
  var_count = layout.count;
  var.resize(vertices * static_cast<std::size_t>(layout.count));
}

void run_vertex_stage(const Mesh& mesh, const VertexStageParams& p, std::size_t begin, std::size_t end, VertexBuffer& out) {
  const VaryingLayout& L = p.layout;

  // Positions: clip space, outcode, snapped screen position. Written out rather than through
  // glm::mat4 * vec4 so the loop stays tight; the arithmetic is GLM's, term for term
  // ((m0 x + m1 y) + (m2 z + m3 w), with w = 1), so the results are the same bits.
  // Eight at a time where the backend has AVX2, then four (SSE2), then the last few one by one.
  const std::size_t sse2_from = p.wide.positions ? p.wide.positions(mesh, p, begin, end, out) : begin;
  const std::size_t scalar_from = position_loop<Sse2>(mesh, p, sse2_from, end, out);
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
  // Phong without point lights (the canonical scenes) needs only the normals: eight or four at a time.
  std::size_t per_vertex_from = begin;
  if (!need_world && L.light < 0) {
    const std::size_t normals_from = p.wide.normals ? p.wide.normals(mesh, p, begin, end, out) : begin;
    per_vertex_from = normal_loop<Sse2>(mesh, p, normals_from, end, out);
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
