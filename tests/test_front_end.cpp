// The geometry front end's vectorized loops against their per-vertex definitions: the vertex
// stage's outcodes and snapped positions must be exactly what outcode() and project_vertex() give
// for each vertex on its own, including the lanes that hold NaN, infinity, w <= 0 or huge values.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include "backend.h"
#include "pipeline/clip.h"
#include "pipeline/edge_function.h"
#include "pipeline/fixed_point.h"
#include "pipeline/primitive_stage.h"
#include "pipeline/screen_triangle.h"
#include "pipeline/setup.h"
#include "pipeline/setup_quad.h"
#include "pipeline/vertex_stage.h"
#include "test_util.h"

namespace tr {
namespace {

// Positions of every kind the stage meets: ordinary ones, ones behind the eye or beyond the guard
// band, exactly on planes, and non-finite or enormous ones.
std::vector<glm::vec3> hostile_positions(std::mt19937& rng, std::size_t n) {
  std::uniform_real_distribution<float> near_scene(-3.0f, 3.0f), wide(-1e6f, 1e6f);
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  const float specials[] = {0.0f, -0.0f, inf, -inf, nan, 1e30f, -1e30f, 1e-40f, 2.5f, -2.5f};
  std::vector<glm::vec3> p(n);
  for (glm::vec3& v : p) {
    for (int c = 0; c < 3; ++c) {
      const unsigned kind = rng() % 16;
      v[c] = kind < 11 ? near_scene(rng) : kind < 14 ? wide(rng) : specials[rng() % std::size(specials)];
    }
  }
  return p;
}

void expect_stage_matches_definition(const glm::mat4& mvp, bool perspective, int width, int height, std::uint32_t seed,
                                     const VertexKernels& kernels) {
  std::mt19937 rng(seed);
  Mesh mesh;
  mesh.positions = hostile_positions(rng, 4099);  // not a multiple of the SIMD width
  mesh.normals.assign(mesh.positions.size(), glm::vec3(0.0f, 1.0f, 0.0f));
  mesh.uvs.assign(mesh.positions.size(), glm::vec2(0.0f));

  VertexStageParams p;
  p.xf.mvp = mvp;
  p.viewport = {width, height};
  p.guard = guard_band_for(width, height);
  p.perspective = perspective;
  p.wide = kernels;
  VertexBuffer out;
  out.resize(mesh.vertex_count(), p.layout);
  // Ranges with odd bounds, as the renderer's vertex blocks would split a mesh; the middle one
  // leaves each loop (8 wide, 4 wide, one by one) some vertices.
  run_vertex_stage(mesh, p, 0, 1027, out);
  run_vertex_stage(mesh, p, 1027, 1040, out);
  run_vertex_stage(mesh, p, 1040, mesh.vertex_count(), out);

  int projected = 0, invalid = 0;
  for (std::size_t v = 0; v < mesh.vertex_count(); ++v) {
    const glm::vec4 clip = clip_position(mvp, mesh.positions[v]);
    const bool finite = std::isfinite(clip.x) && std::isfinite(clip.y) && std::isfinite(clip.z) && std::isfinite(clip.w);
    uint32_t code = kVertexInvalid;
    ProjectedVertex s{};
    if (finite) {
      code = outcode(clip, p.guard);
      if ((code & kOutClip) == 0) {
        s = project_vertex(clip, p.viewport, perspective);
        if (!projection_in_range(s)) code = kVertexInvalid;
      }
    }
    ASSERT_EQ(out.outcode[v], code) << "vertex " << v << " seed " << seed;
    if (code & (kOutClip | kVertexInvalid)) {
      invalid += (code & kVertexInvalid) != 0;
      continue;
    }
    ++projected;
    const ProjectedVertex& got = out.screen[v];
    ASSERT_EQ(got.x, s.x) << "vertex " << v << " seed " << seed;
    ASSERT_EQ(got.y, s.y) << "vertex " << v << " seed " << seed;
    ASSERT_EQ(std::memcmp(&got.depth, &s.depth, 4), 0) << "vertex " << v << " seed " << seed;
    ASSERT_EQ(std::memcmp(&got.inv_w, &s.inv_w, 4), 0) << "vertex " << v << " seed " << seed;
  }
  // The mix really reached both kinds of lane.
  EXPECT_GT(projected, 200) << "seed " << seed;
  EXPECT_GT(invalid, 100) << "seed " << seed;
}

// The vertex loops every backend of this CPU uses (the SSE2 ones alone, and the AVX2 ones before
// them), each of which must give the definition's bits.
std::vector<std::pair<const char*, VertexKernels>> vertex_kernel_sets() {
  std::vector<std::pair<const char*, VertexKernels>> sets{{"sse2", VertexKernels{}}};
  if (backend_supported(Backend::Avx2)) sets.push_back({"avx2", backend_vertex_kernels(Backend::Avx2)});
  else std::printf("[ SKIPPED  ] the AVX2 vertex loops: this CPU has no AVX2\n");
  return sets;
}

void expect_stage_matches_definition(const glm::mat4& mvp, bool perspective, int width, int height, std::uint32_t seed) {
  for (const auto& [name, kernels] : vertex_kernel_sets()) {
    SCOPED_TRACE(name);
    expect_stage_matches_definition(mvp, perspective, width, height, seed, kernels);
  }
}

TEST(FrontEndVertexStage, PerspectiveMatchesPerVertexDefinition) {
  const glm::mat4 view = glm::lookAt(glm::vec3(0, 0, 2.5f), glm::vec3(0), glm::vec3(0, 1, 0));
  for (std::uint32_t seed = 1; seed <= 4; ++seed) {
    const glm::mat4 proj = glm::perspective(glm::radians(60.0f), 1920.0f / 1080.0f, 0.1f, 100.0f);
    expect_stage_matches_definition(proj * view, true, 1920, 1080, seed);
    expect_stage_matches_definition(proj * view, true, 240, 134, seed + 100);
  }
}

// Phong's varyings: UVs copied and normals through the normal matrix, as glm computes them.
TEST(FrontEndVertexStage, NormalsAndUVsMatchGlm) {
  std::mt19937 rng(7);
  Mesh mesh;
  mesh.positions = hostile_positions(rng, 1031);
  mesh.normals = hostile_positions(rng, 1031);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) mesh.uvs.push_back({u(rng), u(rng)});
  for (const auto& [name, kernels] : vertex_kernel_sets()) {
    SCOPED_TRACE(name);
    for (const bool with_uv : {true, false}) {
      VertexStageParams p;
      p.wide = kernels;
      p.xf.mvp = glm::perspective(glm::radians(60.0f), 1.5f, 0.1f, 100.0f);
      const glm::mat4 model = glm::rotate(glm::scale(glm::mat4(1.0f), glm::vec3(1.5f, 0.7f, 2.0f)), 0.7f, glm::vec3(0.3f, 1.0f, 0.2f));
      p.xf.normal = glm::inverseTranspose(glm::mat3(model));
      p.viewport = {320, 200};
      p.guard = guard_band_for(320, 200);
      if (with_uv) p.layout.uv = 0;
      p.layout.normal = with_uv ? 2 : 0;
      p.layout.count = with_uv ? 5 : 3;
      VertexBuffer out;
      out.resize(mesh.vertex_count(), p.layout);
      run_vertex_stage(mesh, p, 3, mesh.vertex_count(), out);
      for (std::size_t v = 3; v < mesh.vertex_count(); ++v) {
        const float* got = out.varyings(v);
        const glm::vec3 n = p.xf.normal * mesh.normals[v];
        for (int c = 0; c < 3; ++c) ASSERT_EQ(std::memcmp(&got[p.layout.normal + c], &n[c], 4), 0) << "vertex " << v << " component " << c;
        if (with_uv) {
          ASSERT_EQ(std::memcmp(&got[0], &mesh.uvs[v].x, 4), 0) << "vertex " << v;
          ASSERT_EQ(std::memcmp(&got[1], &mesh.uvs[v].y, 4), 0) << "vertex " << v;
        }
      }
    }
  }
}

TEST(FrontEndVertexStage, OrthographicMatchesPerVertexDefinition) {
  const glm::mat4 view = glm::lookAt(glm::vec3(0, 0, 2.5f), glm::vec3(0), glm::vec3(0, 1, 0));
  const glm::mat4 proj = glm::ortho(-2.0f, 2.0f, -1.2f, 1.2f, 0.1f, 100.0f);
  for (std::uint32_t seed = 10; seed <= 13; ++seed) expect_stage_matches_definition(proj * view, false, 640, 360, seed);
}

// The rounding of first_centre_at_or_after() (add and shift) against its definition,
// ceil((v - 1/2) / 1) in fixed point, on both sides of zero.
TEST(FrontEndSetup, FirstCentreIsTheCeilingDefinition) {
  for (int64_t v = -70000; v <= 70000; ++v) {
    const int64_t shifted = v - kSubpixelHalf;
    int64_t q = shifted / kSubpixelOne;
    if (shifted % kSubpixelOne != 0 && shifted > 0) ++q;  // ceil of the exact quotient
    ASSERT_EQ(first_centre_at_or_after(v), q) << v;
  }
}

// Plane i of a triangle, written the plain way (the definition setup_triangle's SSE2 code must
// reproduce bit for bit): dx = da1 kx1 + da2 kx2, dy = da1 ky1 + da2 ky2, c = a0 - dx px0 - dy py0.
Plane plane_definition(const ScreenTriangle& t, double a0, double a1, double a2) {
  const double px0 = t.x[0] / double(kSubpixelOne) - t.bx0, py0 = t.y[0] / double(kSubpixelOne) - t.by0;
  const double e1x = (double(t.x[1]) - t.x[0]) / kSubpixelOne, e1y = (double(t.y[1]) - t.y[0]) / kSubpixelOne;
  const double e2x = (double(t.x[2]) - t.x[0]) / kSubpixelOne, e2y = (double(t.y[2]) - t.y[0]) / kSubpixelOne;
  const double inv_det = 1.0 / (e1x * e2y - e2x * e1y);
  const double kx1 = e2y * inv_det, kx2 = -e1y * inv_det, ky1 = -e2x * inv_det, ky2 = e1x * inv_det;
  const double da1 = a1 - a0, da2 = a2 - a0;
  const double dx = da1 * kx1 + da2 * kx2, dy = da1 * ky1 + da2 * ky2;
  return Plane{static_cast<float>(a0 - dx * px0 - dy * py0), static_cast<float>(dx), static_cast<float>(dy)};
}

void expect_same_plane(const Plane& got, const Plane& want, const char* what, int tri) {
  ASSERT_EQ(std::memcmp(&got, &want, sizeof(Plane)), 0)
      << what << " of triangle " << tri << ": got (" << got.c << ", " << got.dx << ", " << got.dy << ") want (" << want.c << ", "
      << want.dx << ", " << want.dy << ")";
}

TEST(FrontEndSetup, PlanesMatchTheDefinitionBitForBit) {
  std::mt19937 rng(2026);
  std::uniform_int_distribution<int32_t> big(-600 * kSubpixelOne, 2500 * kSubpixelOne), small(-8 * kSubpixelOne, 8 * kSubpixelOne);
  std::uniform_real_distribution<float> val(-4.0f, 4.0f), w(0.01f, 10.0f);
  alignas(16) std::byte storage[sizeof(ScreenTriangle) + 12 * kMaxAttributePlanes + 16];
  ScreenTriangle* t = reinterpret_cast<ScreenTriangle*>(storage);
  int checked = 0;
  for (int tri = 0; tri < 20000; ++tri) {
    SetupInput in{};
    const bool tiny = tri % 2 == 0;
    const int32_t ox = big(rng), oy = big(rng);
    float var[3][kMaxAttributePlanes];
    for (int i = 0; i < 3; ++i) {
      in.v[i].x = tiny ? ox + small(rng) : big(rng);
      in.v[i].y = tiny ? oy + small(rng) : big(rng);
      in.v[i].inv_w = w(rng);
      in.v[i].depth = in.v[i].inv_w;
      for (float& a : var[i]) a = val(rng);
      in.var[i] = var[i];
    }
    SetupParams p;
    p.viewport = {1920, 1080};
    p.cull = CullMode::None;
    p.perspective = tri % 3 != 0;
    p.varying_count = 1 + tri % kMaxAttributePlanes;  // odd and even counts
    if (setup_triangle(in, p, t) != SetupResult::Ok) continue;
    ++checked;
    // The stored vertices are the input's, rotated to start at the minimum (y, x).
    int first = -1;
    for (int i = 0; i < 3; ++i)
      if (t->x[0] == in.v[i].x && t->y[0] == in.v[i].y && t->x[1] == in.v[(i + 1) % 3].x) first = i;
    ASSERT_GE(first, 0) << "triangle " << tri;
    const ProjectedVertex* v[3] = {&in.v[first], &in.v[(first + 1) % 3], &in.v[(first + 2) % 3]};
    expect_same_plane(t->depth, plane_definition(*t, v[0]->depth, v[1]->depth, v[2]->depth), "depth", tri);
    for (int k = 0; k < p.varying_count; ++k) {
      auto a = [&](int i) {
        const int src = (first + i) % 3;
        return static_cast<double>(var[src][k]) * (p.perspective ? static_cast<double>(in.v[src].inv_w) : 1.0);
      };
      expect_same_plane(t->planes()[k], plane_definition(*t, a(0), a(1), a(2)), "attribute plane", tri);
    }
  }
  EXPECT_GT(checked, 8000);
}

// Setup drops a triangle whose box holds a few pixel centres when it covers none of them. That
// verdict must be the coverage definition's: a triangle setup keeps may still cover nothing when its
// box is larger, but one it drops must cover nothing, and one with a small box it keeps must cover a
// centre. Tiny triangles everywhere, at the frame's edges (boxes clamped) and reaching far outside.
TEST(FrontEndSetup, SmallBoxEmptyExactlyWhenNoCentreIsCovered) {
  std::mt19937 rng(7);
  constexpr int kW = 64, kH = 48;
  std::uniform_int_distribution<int32_t> anchor(-2 * kSubpixelOne, (kW + 2) * kSubpixelOne), near(-3 * kSubpixelOne, 3 * kSubpixelOne),
      far(-40000 * kSubpixelOne, 40000 * kSubpixelOne);
  alignas(16) std::byte storage[sizeof(ScreenTriangle) + 12 * kMaxAttributePlanes + 16];
  ScreenTriangle* t = reinterpret_cast<ScreenTriangle*>(storage);
  const float var[kMaxAttributePlanes] = {};
  int dropped = 0, kept_small = 0;
  for (int tri = 0; tri < 200000; ++tri) {
    SetupInput in{};
    const int32_t ox = anchor(rng), oy = anchor(rng) * kH / kW;
    for (int i = 0; i < 3; ++i) {
      const bool reach = tri % 7 == 0 && i == 2;  // one vertex far away: the box is the clamped corner
      in.v[i].x = reach ? far(rng) : ox + near(rng);
      in.v[i].y = reach ? far(rng) : oy + near(rng);
      in.v[i].inv_w = in.v[i].depth = 1.0f;
      in.var[i] = var;
    }
    SetupParams p;
    p.viewport = {kW, kH};
    p.cull = CullMode::None;
    p.varying_count = 2;
    const SetupResult r = setup_triangle(in, p, t);
    if (r == SetupResult::Degenerate) continue;
    // The box as setup defines it, and the definition's coverage over it.
    int32_t xs[3], ys[3];
    for (int i = 0; i < 3; ++i) xs[i] = in.v[i].x, ys[i] = in.v[i].y;
    const int bx0 = std::max(first_centre_at_or_after(*std::min_element(xs, xs + 3)), 0);
    const int bx1 = std::min(first_centre_at_or_after(*std::max_element(xs, xs + 3)), kW);
    const int by0 = std::max(first_centre_at_or_after(*std::min_element(ys, ys + 3)), 0);
    const int by1 = std::min(first_centre_at_or_after(*std::max_element(ys, ys + 3)), kH);
    const EdgeFunctions e = make_edge_functions(xs, ys);
    bool covered = false;
    for (int y = by0; y < by1; ++y)
      for (int x = bx0; x < bx1; ++x) covered = covered || e.covers_pixel(x, y);
    const bool small_box = bx0 < bx1 && by0 < by1 && (bx1 - bx0) * (by1 - by0) <= 4;
    if (r == SetupResult::Empty) {
      ++dropped;
      ASSERT_FALSE(covered) << "triangle " << tri << " covers a centre but was dropped";
    } else {
      ASSERT_EQ(r, SetupResult::Ok);
      if (small_box) {
        ++kept_small;
        ASSERT_TRUE(covered) << "triangle " << tri << " has a box of " << (bx1 - bx0) << " x " << (by1 - by0)
                             << " centres, covers none and was kept";
      }
    }
  }
  EXPECT_GT(dropped, 20000);
  EXPECT_GT(kept_small, 20000);
}

// The size flags (screen_triangle.h), spelled out in 64 bits from a header setup wrote (v0 its topmost vertex).
uint8_t spelled_out_size_flags(const ScreenTriangle& t) {
  int64_t reach = 0;
  for (int i = 1; i < 3; ++i) reach = std::max({reach, std::abs(int64_t{t.x[i]} - t.x[0]), int64_t{t.y[i]} - t.y[0]});
  if (reach > 64 * kSubpixelOne) return 0;
  const int64_t area2 = (int64_t{t.x[1]} - t.x[0]) * (int64_t{t.y[2]} - t.y[0]) - (int64_t{t.x[2]} - t.x[0]) * (int64_t{t.y[1]} - t.y[0]);
  const int64_t pixels256 = 2 * 256 * kSubpixelOne * kSubpixelOne;  // twice 256 pixels
  return static_cast<uint8_t>(kTriNear | (reach <= 16 * kSubpixelOne ? kTriNear16 : 0) | (reach <= 32 * kSubpixelOne ? kTriNear32 : 0) |
                              (std::abs(area2) <= pixels256 ? kTriArea256 : 0) | (std::abs(area2) <= 2 * pixels256 ? kTriArea512 : 0) |
                              (area2 > 0 ? kTriPositiveArea : 0));
}

// The avx2 and avx512 backends set up four triangles at a time (setup_quad.h, a build for each);
// the scalar backend's setup_triangle is the definition. For every lane: kept exactly when
// setup_triangle keeps the triangle, and then the same bytes (header and planes). Tiny triangles
// (the probe in 32 bits), tiny boxes with a vertex far away (the probe on the header, in 64 bits),
// large ones, boxes clamped at every edge of the frame, both projections and every varying count.
class FrontEndSetupQuad : public ::testing::TestWithParam<Backend> {};

TEST_P(FrontEndSetupQuad, FourAtATimeMatchesSetupTriangleByteForByte) {
  if (!backend_supported(GetParam())) GTEST_SKIP() << "this CPU has no " << backend_name(GetParam());
  const SetupQuadFn quad_fn = backend_setup_quad(GetParam());
  ASSERT_NE(quad_fn, nullptr);
  std::mt19937 rng(4242);
  constexpr int kW = 200, kH = 120, kVertices = 3001;
  std::uniform_int_distribution<int32_t> anchor(-4 * kSubpixelOne, (kW + 4) * kSubpixelOne), near(-3 * kSubpixelOne, 3 * kSubpixelOne),
      mid(-40 * kSubpixelOne, 40 * kSubpixelOne), far(-20000 * kSubpixelOne, 20000 * kSubpixelOne);
  std::uniform_real_distribution<float> val(-4.0f, 4.0f), w(0.01f, 10.0f);
  int checked = 0, dropped_box = 0, dropped_near = 0, dropped_far = 0;
  int sizes[64] = {};  // kept triangles by their size flags
  for (int round = 0; round < 24; ++round) {
    const int var_count = round % (kMaxAttributePlanes + 1);  // 0 to 11
    const bool perspective = round % 3 != 2;
    // Clusters of three vertices: tiny, a few pixels, one of three far away, and tiny at a corner
    // of the frame with one far away beyond it (a clamped box of a few centres).
    std::vector<ProjectedVertex> screen(kVertices);
    std::uniform_int_distribution<int32_t> beyond(100 * kSubpixelOne, 20000 * kSubpixelOne);
    for (int v = 0; v < kVertices; v += 3) {
      const int kind = (v / 3) % 5;
      const int corner = static_cast<int>(rng() % 4);
      const int32_t cx = corner % 2 ? kW * kSubpixelOne : 0, cy = corner / 2 ? kH * kSubpixelOne : 0;
      const int32_t sx = corner % 2 ? 1 : -1, sy = corner / 2 ? 1 : -1;  // away from the frame
      const int32_t ox = kind == 4 ? cx : anchor(rng), oy = kind == 4 ? cy : anchor(rng) * kH / kW;
      for (int i = 0; i < 3 && v + i < kVertices; ++i) {
        ProjectedVertex& pv = screen[static_cast<std::size_t>(v + i)];
        const bool reach = (kind == 3 || kind == 4) && i == 2;
        pv.x = reach ? (kind == 4 ? cx + sx * beyond(rng) : far(rng)) : ox + (kind == 2 ? mid(rng) : near(rng));
        pv.y = reach ? (kind == 4 ? cy + sy * beyond(rng) : far(rng)) : oy + (kind == 2 ? mid(rng) : near(rng));
        if (kind == 0 && v % 2 == 0) {  // on the half-pixel grid: edges through pixel centres (the fill rule)
          pv.x &= ~(kSubpixelHalf - 1);
          pv.y &= ~(kSubpixelHalf - 1);
        }
        pv.inv_w = w(rng);
        pv.depth = kind == 1 ? val(rng) : pv.inv_w;
      }
    }
    std::vector<float> varyings(static_cast<std::size_t>(kVertices) * static_cast<std::size_t>(var_count));
    for (float& a : varyings) a = val(rng);
    const SetupQuadSource src{screen.data(), varyings.data(), var_count, perspective, Viewport{kW, kH}};
    SetupParams p;
    p.viewport = {kW, kH};
    p.cull = CullMode::None;
    p.perspective = perspective;
    p.varying_count = var_count;
    const uint32_t bytes = screen_triangle_bytes(var_count);
    const std::size_t compared = sizeof(ScreenTriangle) + 12u * static_cast<std::size_t>(var_count);  // (not the padding)
    alignas(16) std::byte quad_out[4 * (sizeof(ScreenTriangle) + 12 * kMaxAttributePlanes + 16)];
    alignas(16) std::byte one[sizeof(ScreenTriangle) + 12 * kMaxAttributePlanes + 16];
    for (int n = 0; n < 2000; ++n) {
      SetupQuad q;
      SetupResult want[kQuadLanes];
      for (int l = 0; l < kQuadLanes; ++l) {
        // A cluster's three vertices in some order (any winding), or any three.
        uint32_t idx[3];
        const uint32_t c = static_cast<uint32_t>(rng() % (kVertices / 3)) * 3;
        for (int i = 0; i < 3; ++i) idx[i] = rng() % 8 == 0 ? static_cast<uint32_t>(rng() % kVertices) : c + static_cast<uint32_t>(i);
        if (rng() % 2) std::swap(idx[1], idx[2]);
        SetupInput in{};
        for (int i = 0; i < 3; ++i) {
          q.vertex[i][l] = idx[i];
          in.v[i] = screen[idx[i]];
          in.var[i] = varyings.data() + static_cast<std::size_t>(idx[i]) * static_cast<std::size_t>(var_count);
        }
        q.draw[l] = static_cast<uint32_t>(100 + l);
        p.draw = static_cast<uint16_t>(100 + l);
        want[l] = setup_triangle(in, p, reinterpret_cast<ScreenTriangle*>(one));
        if (want[l] == SetupResult::Degenerate) {  // (the primitive stage never queues those)
          --l;
          continue;
        }
      }
      const unsigned kept = quad_fn(src, q, quad_out, bytes);
      // Again, one lane at a time, for the bytes each kept lane must have.
      const std::byte* at = quad_out;
      for (int l = 0; l < kQuadLanes; ++l) {
        SetupInput in{};
        for (int i = 0; i < 3; ++i) {
          in.v[i] = screen[q.vertex[i][l]];
          in.var[i] = varyings.data() + static_cast<std::size_t>(q.vertex[i][l]) * static_cast<std::size_t>(var_count);
        }
        p.draw = static_cast<uint16_t>(100 + l);
        ASSERT_EQ(setup_triangle(in, p, reinterpret_cast<ScreenTriangle*>(one)), want[l]);
        ASSERT_EQ((kept >> l & 1u) != 0, want[l] == SetupResult::Ok)
            << "round " << round << ", quad " << n << ", lane " << l << ": kept " << kept;
        if (want[l] != SetupResult::Ok) {
          // Which way it went: an empty box, or the probe with the vertices near (32 bits) or far.
          int32_t xs[3], ys[3];
          for (int i = 0; i < 3; ++i) xs[i] = in.v[i].x, ys[i] = in.v[i].y;
          const bool box = std::max(first_centre_at_or_after(*std::min_element(xs, xs + 3)), 0) <
                               std::min(first_centre_at_or_after(*std::max_element(xs, xs + 3)), kW) &&
                           std::max(first_centre_at_or_after(*std::min_element(ys, ys + 3)), 0) <
                               std::min(first_centre_at_or_after(*std::max_element(ys, ys + 3)), kH);
          const bool near_probe = *std::max_element(xs, xs + 3) - *std::min_element(xs, xs + 3) <= (1 << 14) &&
                                  *std::max_element(ys, ys + 3) - *std::min_element(ys, ys + 3) <= (1 << 14);
          ++(box ? (near_probe ? dropped_near : dropped_far) : dropped_box);
          continue;
        }
        ASSERT_EQ(std::memcmp(at, one, compared), 0) << "round " << round << ", quad " << n << ", lane " << l << ", "
                                                     << var_count << " varyings";
        const ScreenTriangle& kept_t = *reinterpret_cast<const ScreenTriangle*>(one);
        ASSERT_EQ(kept_t.flags, spelled_out_size_flags(kept_t)) << "round " << round << ", quad " << n << ", lane " << l;
        ++sizes[kept_t.flags & 63];
        at += bytes;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 100000);
  EXPECT_GT(dropped_box, 2000);
  EXPECT_GT(dropped_near, 2000);
  EXPECT_GT(dropped_far, 200);
  // Every kind of size seen, of either sign: far; within 16, 32 or 64 pixels with at most 256
  // pixels; within 32 or 64 with 257 to 512 pixels, and with more (within 32 pixels, more than
  // 512 is a near-right triangle, rarer in this soup).
  EXPECT_GT(sizes[0], 1000);
  const int near16 = kTriNear | kTriNear16 | kTriNear32, near32 = kTriNear | kTriNear32, area256 = kTriArea256 | kTriArea512;
  for (const int f : {near16 | area256, near32 | area256, kTriNear | area256, near32 | kTriArea512, kTriNear | kTriArea512, near32,
                      int{kTriNear}}) {
    const int least = f == near32 ? 10 : 100;
    EXPECT_GT(sizes[f], least) << "flags " << f;
    EXPECT_GT(sizes[f | kTriPositiveArea], least) << "flags " << (f | kTriPositiveArea);
  }
  std::printf("four at a time: %d kept, %d dropped (%d empty boxes, %d probed near, %d probed far)\n", checked,
              dropped_box + dropped_near + dropped_far, dropped_box, dropped_near, dropped_far);
}

INSTANTIATE_TEST_SUITE_P(Backends, FrontEndSetupQuad, ::testing::Values(Backend::Avx2, Backend::Avx512), test::backend_param_name);

// The avx512 backend's cull pass of banded frames (band_cull.h) against the scalar pass: the same
// lists for every band, entry for entry, and the same counts, over vertices of every outcome
// (invalid, outside, to be clipped, zero area, either facing, over one, two or many tile rows),
// for 1 to 17 bands (1: an unbanded frame's list; 17: beyond the kernel, all scalar), rows dealt
// in turn or at random, frames of up to 32 tile rows (the table in registers) and more (gathered),
// every cull mode, and runs that do not start or end on a multiple of 16.
TEST(FrontEndBandCull, SixteenAtATimeListsWhatTheScalarPassLists) {
  if (!backend_supported(Backend::Avx512)) GTEST_SKIP() << "this CPU has no avx512";
  const BandCullFn wide = backend_band_cull(Backend::Avx512);
  ASSERT_NE(wide, nullptr);
  std::mt19937 rng(777);
  std::size_t groups_listed = 0, entries = 0, tall = 0;
  uint64_t outcomes[5] = {};  // invalid, outside, degenerate, back-facing, listed
  for (int round = 0; round < 60; ++round) {
    const int tile = 16 << (round % 4), height = round % 2 ? 1080 : 300, width = 640;
    const TileGrid grid(width, height, tile);
    const int bands = 1 + round % 17;
    std::vector<uint16_t> rows(static_cast<std::size_t>(grid.tiles_y));
    for (std::size_t r = 0; r < rows.size(); ++r) rows[r] = static_cast<uint16_t>(round % 3 ? rng() % bands : r % bands);
    const int vertices = 3000;
    VertexBuffer vb;
    vb.outcode.resize(vertices + 1);  // (with the invalid entry past the vertices, as VertexBuffer::resize makes it)
    vb.outcode[vertices] = kVertexInvalid;
    vb.screen.resize(vertices + 1);
    std::uniform_int_distribution<int32_t> px(-40 * kSubpixelOne, (width + 40) * kSubpixelOne),
        py(-40 * kSubpixelOne, (height + 40) * kSubpixelOne), step(-3 * kSubpixelOne, 3 * kSubpixelOne),
        big(-300 * kSubpixelOne, 300 * kSubpixelOne);
    for (int v = 0; v < vertices; ++v) {
      const unsigned kind = rng() % 32;
      // Clusters of three neighbours (small triangles), some reaching far (over many rows).
      ProjectedVertex& s = vb.screen[v];
      if (v % 3 == 0) {  // a cluster of three a triangle's
        s.x = px(rng);
        s.y = py(rng);
      } else {
        const ProjectedVertex& prev = vb.screen[v - 1];
        s.x = prev.x + (kind == 9 ? big(rng) : step(rng));
        s.y = prev.y + (kind == 10 ? big(rng) : step(rng));
      }
      s.depth = s.inv_w = 1.0f;
      // Outside the frame's left or top edge as the position says (so that neighbours share it),
      // now and then invalid or to be clipped.
      vb.outcode[v] = (s.x < 0 ? kOutLeft : 0u) | (s.y < 0 ? kOutTop : 0u) |
                      (kind == 0 ? kVertexInvalid : kind == 1 ? kOutNear : kind == 2 ? kOutGuardLeft : 0u);
    }
    Mesh mesh;
    const std::size_t tris = 2000 + round;
    for (std::size_t t = 0; t < tris; ++t) {
      const uint32_t a = 3 * static_cast<uint32_t>(rng() % (vertices / 3 - 3));
      const bool far = rng() % 64 == 0;  // a few reach another cluster (in a group of 16, a quarter)
      uint32_t i[3] = {a, a + 1, a + 2 + (far ? 3 * static_cast<uint32_t>(1 + rng() % 2) : 0u)};
      if (rng() % 16 == 0) i[2] = i[1];  // zero area
      if (rng() % 128 == 0) i[rng() % 3] = rng() % 3 ? vertices + static_cast<uint32_t>(rng() % 4) : ~0u;  // past the vertices
      if (rng() % 2) std::swap(i[1], i[2]);
      mesh.indices.insert(mesh.indices.end(), i, i + 3);
    }
    PrimitiveStageParams p;
    p.mesh = &mesh;
    p.vertices = &vb;
    p.grid = &grid;
    p.setup.viewport = {width, height};
    p.setup.cull = round % 5 == 4 ? CullMode::None : round % 5 == 3 ? CullMode::Front : CullMode::Back;
    p.band = TileBand{0, bands, rows.data()};
    const std::size_t begin = round % 7, end = tris - round % 5;
    std::vector<BandList> want(static_cast<std::size_t>(bands)), got(static_cast<std::size_t>(bands));
    FrameStats sw, sg;
    cull_for_bands(p, begin, end, want.data(), sw);
    p.band_cull = wide;
    cull_for_bands(p, begin, end, got.data(), sg);
    const std::string what = "round " + std::to_string(round) + ", " + std::to_string(bands) + " bands, tile " + std::to_string(tile);
    for (int b = 0; b < bands; ++b) {
      ASSERT_TRUE(std::ranges::equal(got[b].entries(), want[b].entries())) << what << ", band " << b;
      entries += want[b].size();
    }
    EXPECT_EQ(sg.triangles_submitted, sw.triangles_submitted) << what;
    EXPECT_EQ(sg.dropped_invalid, sw.dropped_invalid) << what;
    EXPECT_EQ(sg.culled_outside, sw.culled_outside) << what;
    EXPECT_EQ(sg.dropped_degenerate, sw.dropped_degenerate) << what;
    EXPECT_EQ(sg.culled_backface, sw.culled_backface) << what;
    outcomes[0] += sw.dropped_invalid;
    outcomes[1] += sw.culled_outside;
    outcomes[2] += sw.dropped_degenerate;
    outcomes[3] += sw.culled_backface;
    if (bands <= kBandCullMaxBands) {  // how many groups the kernel lists itself
      int32_t table[kBandCullMaxRows] = {};
      for (std::size_t r = 0; r < rows.size(); ++r) table[r] = rows[r];
      const BandCullInput in{mesh.indices.data(), vb.outcode.data(), vb.screen.data(), vertices, table, grid.tiles_y, height,
                             grid.shift, bands, p.setup.cull == CullMode::Back, p.setup.cull == CullMode::Front};
      uint32_t lists[kBandCullMaxBands][kBandCullLanes];
      uint32_t* out[kBandCullMaxBands];
      for (int b = 0; b < kBandCullMaxBands; ++b) out[b] = lists[b];
      unsigned count[kBandCullMaxBands];
      EarlyCounts counts;
      for (std::size_t t = begin; t + kBandCullLanes <= end; t += kBandCullLanes) groups_listed += wide(in, t, out, count, counts);
    }
    for (std::size_t t = begin; t < end; ++t) {  // triangles over more than two tile rows (the scalar pass's)
      auto at = [&](std::size_t k) -> const ProjectedVertex& { return vb.screen[std::min<uint32_t>(mesh.indices[3 * t + k], vertices)]; };
      const ProjectedVertex &a = at(0), &b = at(1), &c = at(2);
      const int y0 = std::clamp(first_centre_at_or_after(std::min({a.y, b.y, c.y})), 0, height - 1);
      const int y1 = std::clamp(first_centre_at_or_after(std::max({a.y, b.y, c.y})), 1, height);
      if (((y1 - 1) >> grid.shift) > (y0 >> grid.shift) + 1) ++tall;
    }
  }
  EXPECT_GT(tall, 1000u);
  EXPECT_GT(groups_listed, 3000u);
  for (int k = 0; k < 4; ++k) EXPECT_GT(outcomes[k], 500u) << "outcome " << k << " too rare to test";
  EXPECT_GT(entries, 50000u);
  std::printf("band cull: %zu entries listed, %zu groups listed by the kernel, %zu triangles over 3+ tile rows\n", entries,
              groups_listed, tall);
}

}  // namespace
}  // namespace tr
