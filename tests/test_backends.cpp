// Bit-exactness across backends, thread counts and tile sizes (DESIGN.md "Bit-exact"): every
// supported backend, with any threads and tile size, writes colour and depth byte-identical to the
// scalar reference rendered on one thread with 64-pixel tiles. Checked on the canonical scenes
// (several frames, every shading mode, both projections), on seeded random triangle soups through
// the real Renderer, for determinism, and for exact translation invariance per backend.
//
// TILERAST_QUICK=1 cuts the matrix to a small subset (the default in sanitizer and unoptimized
// builds; TILERAST_QUICK=0 forces the full matrix there).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include <glm/glm.hpp>

#include "backend.h"
#include "pipeline/fixed_point.h"
#include "pipeline/frame_compare.h"
#include "pipeline/framebuffer.h"
#include "pipeline/raster.h"
#include "pipeline/setup.h"
#include "pipeline/tile_bins.h"
#include "renderer.h"
#include "scene/canonical_scenes.h"
#include "scene/model.h"
#include "scene/texture.h"
#include "test_util.h"

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define TILERAST_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define TILERAST_SANITIZED 1
#endif
#endif
#ifndef TILERAST_SANITIZED
#define TILERAST_SANITIZED 0
#endif

namespace tr {
namespace {

constexpr Backend kAllBackends[] = {Backend::Scalar, Backend::Sse41, Backend::Avx2, Backend::Avx512};
constexpr int kThreads[] = {1, 2, 3, 8};
constexpr int kTiles[] = {16, 32, 64, 128};
constexpr ShadingMode kModes[] = {ShadingMode::Unlit, ShadingMode::Flat, ShadingMode::Gouraud, ShadingMode::Phong};

bool quick_mode() {
  static const bool quick = [] {
    if (const char* env = std::getenv("TILERAST_QUICK"); env && *env) return std::strcmp(env, "0") != 0;
#if TILERAST_SANITIZED || !defined(__OPTIMIZE__)
    return true;
#else
    return false;
#endif
  }();
  return quick;
}

struct Config {
  Backend backend;
  int threads, tile;
};

std::string describe(const Config& c) {
  return std::string("backend ") + backend_name(c.backend) + ", threads " + std::to_string(c.threads) + ", tile " +
         std::to_string(c.tile);
}

// Renderers are kept per configuration: a steady-state frame reuses its buffers, as in the program.
Renderer& renderer_for(const Config& c) {
  static std::map<std::tuple<int, int, int>, std::unique_ptr<Renderer>> cache;
  auto& r = cache[{static_cast<int>(c.backend), c.threads, c.tile}];
  if (!r) r = std::make_unique<Renderer>(RendererConfig{c.backend, c.threads, c.tile});
  return *r;
}

SceneBuilder& builder() {
  static SceneBuilder b;
  return b;
}

uint32_t float_bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

std::string hex(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%08x", v);
  return buf;
}

uint64_t hash_frame(const Framebuffer& fb) {
  uint64_t h = 1469598103934665603ull;
  auto mix = [&h](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  };
  for (int y = 0; y < fb.height(); ++y) {
    mix(fb.color_row(y), static_cast<std::size_t>(fb.width()) * 4);
    mix(fb.depth_row(y), static_cast<std::size_t>(fb.width()) * 4);
  }
  return h;
}

// One image to reproduce: a scene and its settings.
struct Case {
  std::string label;
  const Scene* scene;
  RenderSettings settings;
  int width, height;
};

// What happened to each triangle does not depend on the backend, the threads or the tiles (a banded
// frame counts each triangle in one band; the bands' counts must add up to the same).
void expect_same_triangle_fates(const FrameStats& got, const FrameStats& want, const std::string& what) {
  EXPECT_EQ(got.triangles_submitted, want.triangles_submitted) << what;
  EXPECT_EQ(got.culled_instance, want.culled_instance) << what;
  EXPECT_EQ(got.culled_backface, want.culled_backface) << what;
  EXPECT_EQ(got.culled_outside, want.culled_outside) << what;
  EXPECT_EQ(got.clipped, want.clipped) << what;
  EXPECT_EQ(got.dropped_invalid, want.dropped_invalid) << what;
  EXPECT_EQ(got.dropped_degenerate, want.dropped_degenerate) << what;
  EXPECT_EQ(got.dropped_empty, want.dropped_empty) << what;
  EXPECT_EQ(got.drawn, want.drawn) << what;
  EXPECT_EQ(got.screen_triangles, want.screen_triangles) << what;
}

// Renders `c` with every configuration and expects each to match the scalar reference; returns the
// reference frame's statistics.
FrameStats expect_matches_reference(const Case& c, const std::vector<Config>& configs) {
  Framebuffer ref(c.width, c.height), got(c.width, c.height);
  FrameStats ref_stats;
  renderer_for({Backend::Scalar, 1, 64}).render(*c.scene, c.settings, ref, &ref_stats);
  for (const Config& cfg : configs) {
    got.clear(0xdeadbeefu, -1.0f);  // stale contents must not survive
    FrameStats stats;
    renderer_for(cfg).render(*c.scene, c.settings, got, &stats);
    const std::string diff = compare_frames(ref, got).describe();
    EXPECT_TRUE(diff.empty()) << c.label << ", " << describe(cfg) << ": " << diff;
    EXPECT_EQ(stats.pixels_shaded, ref_stats.pixels_shaded) << c.label << ", " << describe(cfg);
    EXPECT_EQ(stats.pixels_covered, ref_stats.pixels_covered) << c.label << ", " << describe(cfg);
    expect_same_triangle_fates(stats, ref_stats, c.label + ", " + describe(cfg));
  }
  return ref_stats;
}

std::vector<Config> full_matrix(Backend b) {
  std::vector<Config> out;
  for (int t : kThreads)
    for (int s : kTiles) out.push_back({b, t, s});
  return out;
}

// A few (threads, tile) pairs that, taken together, cover every thread count and tile size;
// `rotate` shifts which pairs go together so that different cases see different pairs.
std::vector<Config> some_configs(Backend b, int count, int rotate) {
  std::vector<Config> out;
  for (int i = 0; i < count; ++i) {
    const int k = rotate + i;
    out.push_back({b, kThreads[k % 4], kTiles[(k * 3 + k / 4) % 4]});
  }
  return out;
}

class BackendBitExact : public ::testing::TestWithParam<Backend> {
 protected:
  void SetUp() override {
    if (!backend_supported(GetParam())) GTEST_SKIP() << backend_name(GetParam()) << " is not supported by this CPU (" << cpu_isa_summary() << ")";
  }
};

std::string param_name(const ::testing::TestParamInfo<Backend>& info) { return backend_name(info.param); }

// ---------------------------------------------------------------------------------------------
// Canonical scenes

SceneSpec reduced(const SceneSpec& s) {
  SceneSpec r = s;
  if (s.width > 480) {
    r.width = 480;
    r.height = 270;
  }
  return r;
}

// What every comparison below (and `tilerast check`) reports: the first differing pixel in row
// order, how many colours and depths differ (depth by its bits, so -0 is not 0), nothing of the
// rows' padding.
TEST(FrameCompare, ReportsTheFirstDifferenceAndCountsBothBuffers) {
  Framebuffer a(21, 9), b(21, 9);
  a.clear(0xff204060u, 0.5f);
  b.clear(0xff204060u, 0.5f);
  ASSERT_GT(a.stride(), a.width());  // rows are padded: the padding must not count
  b.color_row(4)[a.width()] = 0x12345678u;
  b.depth_row(4)[a.width()] = 9.0f;
  EXPECT_TRUE(compare_frames(a, b).identical());
  EXPECT_EQ(compare_frames(a, b).describe(), "");

  b.depth_row(2)[7] = -0.0f;
  a.depth_row(2)[7] = 0.0f;
  b.color_row(6)[3] = 0xff204061u;
  b.depth_row(6)[3] = 0.25f;
  b.color_row(8)[20] = 0u;
  const FrameDifference d = compare_frames(a, b);
  EXPECT_FALSE(d.identical());
  EXPECT_EQ(d.x, 7);
  EXPECT_EQ(d.y, 2);
  EXPECT_EQ(d.color_pixels, 2u);
  EXPECT_EQ(d.depth_pixels, 2u);
  EXPECT_EQ(d.describe(),
            "first difference at pixel (7, 2): colour ff204060 (reference) vs ff204060, depth 00000000 (0) vs 80000000 "
            "(-0); 2 colour and 2 depth values differ");

  Framebuffer c(21, 10);
  EXPECT_TRUE(compare_frames(a, c).sizes_differ);
  EXPECT_EQ(compare_frames(a, c).describe(), "the frame sizes differ");
}

TEST_P(BackendBitExact, CanonicalScenesMatchScalar) {
  const Backend b = GetParam();
  const bool quick = quick_mode();
  const std::vector<int> frames = quick ? std::vector<int>{17} : std::vector<int>{0, 17, 123};
  for (const SceneSpec& full : canonical_scenes()) {
    if (full.mesh == "procedural:sphere") continue;  // its own, smaller matrix below
    const SceneSpec spec = reduced(full);
    int rotate = 0;
    for (int frame : frames) {
      for (Projection proj : {Projection::Perspective, Projection::Orthographic}) {
        const Scene scene = builder().build(spec, frame, proj);
        for (ShadingMode mode : kModes) {
          RenderSettings st;
          st.shading = mode;
          const std::string label = spec.name + " " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                                    " frame " + std::to_string(frame) + " " + shading_name(mode) + " " +
                                    (proj == Projection::Perspective ? "perspective" : "orthographic");
          SCOPED_TRACE(label);
          // The whole threads x tiles matrix on the scene's own shading in perspective, a rotating
          // handful of pairs on every other combination.
          const bool primary = mode == full.shading && proj == Projection::Perspective && !quick;
          expect_matches_reference({label, &scene, st, spec.width, spec.height},
                                   primary ? full_matrix(b) : some_configs(b, quick ? 1 : 3, rotate++));
          if (HasFailure()) return;  // one scene's report is enough to start from
        }
      }
    }
  }
}

TEST_P(BackendBitExact, Sphere1mMatchesScalar) {
  const Backend b = GetParam();
  const SceneSpec spec = reduced(*find_scene("sphere-1m"));
  const bool quick = quick_mode();
  struct Variant {
    int frame;
    Projection proj;
    ShadingMode mode;
  };
  std::vector<Variant> variants = {{17, Projection::Perspective, ShadingMode::Phong}};
  if (!quick) variants.push_back({123, Projection::Orthographic, ShadingMode::Gouraud});
  int rotate = 0;
  for (const Variant& v : variants) {
    const Scene scene = builder().build(spec, v.frame, v.proj);
    RenderSettings st;
    st.shading = v.mode;
    const std::string label = "sphere-1m 480x270 frame " + std::to_string(v.frame) + " " + shading_name(v.mode);
    SCOPED_TRACE(label);
    expect_matches_reference({label, &scene, st, spec.width, spec.height}, some_configs(b, quick ? 1 : 2, rotate));
    rotate += 2;
  }
}

// One full-size frame per scene for the best backend on two threads.
TEST(BackendBitExactFullSize, BestBackendTwoThreads) {
  const Backend b = best_backend();
  const int frame = 17;
  for (const SceneSpec& spec : canonical_scenes()) {
    if (quick_mode() && spec.mesh == "procedural:sphere") continue;
    const Scene scene = builder().build(spec, frame, Projection::Perspective);
    RenderSettings st;
    st.shading = spec.shading;
    const std::string label = spec.name + " full size frame " + std::to_string(frame);
    SCOPED_TRACE(label);
    expect_matches_reference({label, &scene, st, spec.width, spec.height}, {{b, 2, 0}});
  }
}

// ---------------------------------------------------------------------------------------------
// Random triangle soups

struct SoupOptions {
  uint32_t seed;
  int triangles;
  int width, height;
  ShadingMode mode;
  Projection proj;
  int texture;  // 0 none, 1 checker, 2 noise of odd size
  int point_lights;
  // 3: each triangle takes one of three materials at random (untextured, checker, noise): the
  // draw state changes within tiles, between deferred and immediate shading (simd/kernel.inl).
  int materials = 1;
};

Texture noise_texture(std::mt19937& rng) {
  Texture t;
  t.width = 37;
  t.height = 23;
  t.source = "noise";
  std::uniform_int_distribution<uint32_t> byte(0, 255);
  for (int i = 0; i < t.width * t.height; ++i) t.texels.push_back(pack_rgba(byte(rng), byte(rng), byte(rng)));
  return t;
}

// Triangles in a box around the canonical camera's view (camera at z = 2.5 looking down -Z, near
// plane at z = 2.4): ordinary, tiny (< 1 px), slivers, huge (crossing the screen many times),
// crossing the near plane, behind the camera, edge-sharing strips and a jittered grid. Both
// windings; random normals (some nearly opposite) and UVs beyond [0, 1].
Model make_soup(const SoupOptions& o) {
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);
  auto uni = [&](float a, float b) { return a + (b - a) * u01(rng); };
  auto rnd3 = [&](float s) { return glm::vec3(uni(-s, s), uni(-s, s), uni(-s, s)); };
  Model m;
  m.source = "soup seed " + std::to_string(o.seed);
  Mesh& mesh = m.mesh;
  auto vertex = [&](const glm::vec3& p) {
    mesh.positions.push_back(p);
    glm::vec3 n = rnd3(1.0f);
    if (glm::length(n) < 1e-3f) n = glm::vec3(0, 0, 1);
    mesh.normals.push_back(glm::normalize(n));
    mesh.uvs.push_back({uni(-2.0f, 3.0f), uni(-2.0f, 3.0f)});
    return static_cast<uint32_t>(mesh.positions.size() - 1);
  };
  auto tri = [&](uint32_t a, uint32_t b, uint32_t c) {
    if (u01(rng) < 0.5f) std::swap(b, c);  // both windings
    mesh.indices.insert(mesh.indices.end(), {a, b, c});
  };
  auto centre = [&] { return glm::vec3(uni(-2.8f, 2.8f), uni(-1.8f, 1.8f), uni(-3.0f, 1.8f)); };

  // A jittered grid: every inner edge shared by two triangles, vertices shared by six.
  {
    const int n = 24;
    const glm::vec3 origin(-1.2f, -1.0f, uni(-0.5f, 0.5f));
    std::vector<uint32_t> ids;
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i)
        ids.push_back(vertex(origin + glm::vec3(2.4f * i / n + uni(-0.02f, 0.02f), 2.0f * j / n + uni(-0.02f, 0.02f),
                                                uni(-0.05f, 0.05f))));
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const uint32_t a = ids[j * (n + 1) + i], b = ids[j * (n + 1) + i + 1], c = ids[(j + 1) * (n + 1) + i],
                       d = ids[(j + 1) * (n + 1) + i + 1];
        mesh.indices.insert(mesh.indices.end(), {a, b, d, a, d, c});
      }
  }
  while (static_cast<int>(mesh.triangle_count()) < o.triangles) {
    const float kind = u01(rng);
    if (kind < 0.35f) {  // ordinary
      const glm::vec3 c = centre();
      const float s = uni(0.02f, 0.4f);
      tri(vertex(c + rnd3(s)), vertex(c + rnd3(s)), vertex(c + rnd3(s)));
    } else if (kind < 0.50f) {  // tiny: well under a pixel
      const glm::vec3 c = centre();
      const float s = uni(0.0005f, 0.006f);
      tri(vertex(c + rnd3(s)), vertex(c + rnd3(s)), vertex(c + rnd3(s)));
    } else if (kind < 0.60f) {  // sliver
      const glm::vec3 a = centre(), d = rnd3(1.5f), e = rnd3(0.002f);
      tri(vertex(a), vertex(a + d), vertex(a + d * uni(0.2f, 0.8f) + e));
    } else if (kind < 0.605f) {  // huge: crosses the screen many times over
      const float z = uni(-4.0f, 1.5f);
      tri(vertex({uni(-40, 40), uni(-40, 40), z}), vertex({uni(-40, 40), uni(-40, 40), z + uni(-1, 1)}),
          vertex({uni(-40, 40), uni(-40, 40), z + uni(-1, 1)}));
    } else if (kind < 0.68f) {  // crossing the near plane (and often the eye plane)
      const glm::vec3 c(uni(-1.0f, 1.0f), uni(-0.7f, 0.7f), uni(-1.0f, 2.0f));
      const glm::vec3 behind(uni(-1.5f, 1.5f), uni(-1.0f, 1.0f), uni(2.41f, 4.5f));
      if (u01(rng) < 0.5f) tri(vertex(c + rnd3(0.5f)), vertex(c + rnd3(0.5f)), vertex(behind));
      else tri(vertex(c + rnd3(0.5f)), vertex(behind), vertex(behind + rnd3(0.8f)));
    } else if (kind < 0.72f) {  // entirely behind the camera
      const glm::vec3 c(uni(-2, 2), uni(-2, 2), uni(2.6f, 6.0f));
      tri(vertex(c + rnd3(0.5f)), vertex(c + rnd3(0.5f)), vertex(c + rnd3(0.5f)));
    } else {  // a strip: each triangle shares an edge with the one before
      const glm::vec3 c = centre();
      const float s = uni(0.01f, 0.25f);
      uint32_t a = vertex(c + rnd3(s)), b = vertex(c + rnd3(s));
      const int len = 2 + static_cast<int>(u01(rng) * 10);
      for (int i = 0; i < len; ++i) {
        const uint32_t d = vertex(mesh.positions[b] + rnd3(s));
        mesh.indices.insert(mesh.indices.end(), {a, b, d});
        a = b;
        b = d;
      }
    }
  }
  mesh.triangle_material.assign(mesh.triangle_count(), 0);
  for (int k = 0; k < o.materials; ++k) {
    const int texture = o.materials == 1 ? o.texture : k % 3;
    Material mat;
    mat.diffuse = {uni(0.3f, 1.0f), uni(0.3f, 1.0f), uni(0.3f, 1.0f)};
    if (texture == 1) mat.texture = std::make_shared<Texture>(make_checker_texture());
    if (texture == 2) mat.texture = std::make_shared<Texture>(noise_texture(rng));
    m.materials.push_back(mat);
  }
  if (o.materials > 1) {
    for (uint16_t& mat : mesh.triangle_material) mat = static_cast<uint16_t>(rng() % static_cast<uint32_t>(o.materials));
  }
  m.update_bounds();
  return m;
}

Scene soup_scene(const Model& m, const SoupOptions& o) {
  Scene s;
  s.camera = canonical_camera(o.width, o.height, o.proj);
  s.lights = canonical_lights();
  std::mt19937 rng(o.seed ^ 0x9e3779b9u);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  for (int i = 0; i < o.point_lights; ++i) {
    s.lights.point.push_back({glm::vec3(u(rng), u(rng), u(rng) + 0.5f), glm::vec3(1.0f, 0.8f, 0.6f), 0.7f});
  }
  ModelInstance inst;
  inst.model = &m;
  s.instances.push_back(inst);
  return s;
}

// A deferred tile numbers each large triangle it draws (simd/kernel.inl) and, when kDeferredTriangles
// numbers are used up, shades what waits and starts again. 1.5 x kDeferredTriangles textured
// triangles of about 1,000 pixels each, at random depths over one 64 x 64 tile, so its numbers run
// out with fragments of many triangles waiting; each triangle's vertices come in a random order.
TEST_P(BackendBitExact, DeferredTileRunsOutOfTriangleNumbers) {
  const Backend b = GetParam();
  std::mt19937 rng(0xdefe44u);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<glm::vec3> pos;
  std::vector<glm::vec2> uvs;
  std::vector<glm::vec3> normals;
  std::vector<uint32_t> idx;
  const int count = static_cast<int>(kDeferredTriangles) * 3 / 2;
  for (int i = 0; i < count; ++i) {
    // Camera at z = 2.5 looking down -Z; at z = 0 the 64-pixel frame spans about [-1.04, 1.04].
    const float z = -0.5f + u(rng), x = -0.9f + 1.2f * u(rng), y = -0.9f + 1.2f * u(rng), s = 1.0f + u(rng);
    const glm::vec3 corner[3] = {{x, y, z}, {x + s, y, z + 0.1f * u(rng)}, {x, y + s, z - 0.1f * u(rng)}};
    const int first = static_cast<int>(rng() % 3u);
    for (int k = 0; k < 3; ++k) {
      idx.push_back(static_cast<uint32_t>(pos.size()));
      pos.push_back(corner[(first + k) % 3]);
      uvs.push_back({u(rng) * 3.0f, u(rng) * 3.0f});
      normals.push_back(glm::normalize(glm::vec3(u(rng) - 0.5f, u(rng) - 0.5f, 1.0f)));
    }
  }
  Model model = test::make_model(pos, idx, uvs, normals);
  model.materials[0].texture = std::make_shared<Texture>(make_checker_texture());
  SoupOptions o{};
  o.width = o.height = 64;
  o.proj = Projection::Perspective;
  const Scene scene = soup_scene(model, o);
  RenderSettings st;
  st.shading = ShadingMode::Phong;
  st.cull = CullMode::None;
  const FrameStats fs = expect_matches_reference({"large textured triangles over one tile", &scene, st, 64, 64}, {{b, 1, 64}, {b, 2, 32}});
  EXPECT_EQ(fs.drawn, static_cast<uint64_t>(count));
  EXPECT_GT(fs.pixels_covered, 500u * static_cast<uint64_t>(count));
}

TEST_P(BackendBitExact, RandomSoupsMatchScalar) {
  const Backend b = GetParam();
  const bool quick = quick_mode();
  // 8 runs x 14,000 triangles: every shading mode, textured and not, three materials mixed, point
  // lights, orthographic.
  const int runs = quick ? 2 : 8, triangles = quick ? 4000 : 14000;
  int total = 0;
  for (int r = 0; r < runs; ++r) {
    SoupOptions o;
    o.seed = 0x5eed0000u + static_cast<uint32_t>(r) * 7919u;
    o.triangles = triangles;
    o.width = r % 2 ? 301 : 320;  // an odd size: partial tiles and row padding
    o.height = r % 2 ? 187 : 240;
    o.mode = kModes[r % 4];
    o.proj = r == 5 ? Projection::Orthographic : Projection::Perspective;
    o.texture = r % 3;
    o.point_lights = (r == 3 || r == 7) ? 2 + r / 4 : 0;
    o.materials = r % 3 == 1 ? 3 : 1;  // (runs 1, 4 and 7: flat, unlit, Phong with point lights)
    SCOPED_TRACE("soup seed " + std::to_string(o.seed) + " (" + shading_name(o.mode) + ", texture " +
                 std::to_string(o.texture) + ", materials " + std::to_string(o.materials) + ", point lights " + std::to_string(o.point_lights) +
                 (o.proj == Projection::Orthographic ? ", orthographic)" : ", perspective)"));
    const Model model = make_soup(o);
    const Scene scene = soup_scene(model, o);
    total += static_cast<int>(model.mesh.triangle_count());
    RenderSettings st;
    st.shading = o.mode;
    st.cull = CullMode::None;
    st.bilinear = o.texture != 0 && r >= 4;  // both texture filters
    const FrameStats fs = expect_matches_reference({"soup seed " + std::to_string(o.seed), &scene, st, o.width, o.height},
                                                   some_configs(b, quick ? 1 : 3, r));
    // The soup is meant to exercise clipping, culling outside the frustum and empty triangles.
    EXPECT_GT(fs.clipped, 0u);
    EXPECT_GT(fs.culled_outside, 0u);
    EXPECT_GT(fs.dropped_empty, 0u);
    EXPECT_GT(fs.pixels_shaded, 0u);
  }
  if (!quick) {
    EXPECT_GE(total, 100000);
  }
}

// ---------------------------------------------------------------------------------------------
// Determinism

// Console-size frames on several threads are banded (frame/banded_frame.cpp): with the tile size fixed, every
// statistic, bin entries included, must be that of the one-thread frame, for any band count; the
// bytes are checked by the matrix above. Clipped triangles (the camera close enough to cut the
// model by the near plane and the guard band) take the bands' clipping path.
TEST_P(BackendBitExact, BandedFramesCountLikeOneThread) {
  const Backend b = GetParam();
  for (const float distance : {2.5f, 0.35f}) {
    SceneSpec spec = *find_scene("spot-console");
    Scene scene = builder().build(spec, 25);
    scene.camera.look_at({0.0f, 0.2f, distance}, {0.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f});
    RenderSettings st;
    Framebuffer ref(spec.width, spec.height), got(spec.width, spec.height);
    FrameStats s1;
    Renderer(RendererConfig{b, 1, 16}).render(scene, st, ref, &s1);
    if (distance < 1.0f) {
      EXPECT_GT(s1.clipped, 0u) << "the close camera must clip";
    }
    for (const int threads : {2, 3, 8}) {
      FrameStats sn;
      got.clear(0xdeadbeefu, -1.0f);
      Renderer(RendererConfig{b, threads, 16}).render(scene, st, got, &sn);
      const std::string what = std::string(backend_name(b)) + ", " + std::to_string(threads) + " threads, camera at " + std::to_string(distance);
      EXPECT_TRUE(compare_frames(ref, got).describe().empty()) << what;
      expect_same_triangle_fates(sn, s1, what);
      EXPECT_EQ(sn.bin_entries, s1.bin_entries) << what;
      EXPECT_EQ(sn.full_tile_entries, s1.full_tile_entries) << what;
      EXPECT_EQ(sn.pixels_covered, s1.pixels_covered) << what;
      EXPECT_EQ(sn.pixels_shaded, s1.pixels_shaded) << what;
    }
  }
}

// Banded frames of several instances: each instance's triangles are culled in slices and listed
// per band separately. Four instances of spot: one seen whole, one overlapping it (the later one
// must lose ties as in one thread), one cut by the near plane, one behind the camera (culled as
// an instance), with every band count that divides the tile rows unevenly.
TEST_P(BackendBitExact, BandedFramesOfSeveralInstancesMatchOneThread) {
  const Backend b = GetParam();
  SceneSpec spec = *find_scene("spot-console");
  Scene scene = builder().build(spec, 40);
  ASSERT_EQ(scene.instances.size(), 1u);
  const ModelInstance spot = scene.instances[0];
  for (const glm::vec3 offset : {glm::vec3(0.35f, 0.1f, -0.3f), glm::vec3(-0.3f, 0.0f, 2.2f), glm::vec3(0.0f, 0.0f, 9.0f)}) {
    ModelInstance more = spot;
    more.transform.translation += offset;
    more.transform.rotation_deg.y += 50.0f;
    scene.instances.push_back(more);
  }
  RenderSettings st;
  Framebuffer ref(spec.width, spec.height), got(spec.width, spec.height);
  FrameStats s1;
  Renderer(RendererConfig{b, 1, 16}).render(scene, st, ref, &s1);
  EXPECT_GT(s1.clipped, 0u) << "the instance at the camera must be clipped";
  EXPECT_GT(s1.culled_instance, 0u) << "the instance behind the camera must be culled";
  for (const int threads : {2, 3, 5}) {
    for (const int tile : {16, 32}) {
      FrameStats sn;
      got.clear(0xdeadbeefu, -1.0f);
      Renderer(RendererConfig{b, threads, tile}).render(scene, st, got, &sn);
      const std::string what = std::string(backend_name(b)) + ", " + std::to_string(threads) + " threads, tile " + std::to_string(tile);
      EXPECT_TRUE(compare_frames(ref, got).describe().empty()) << what;
      expect_same_triangle_fates(sn, s1, what);
      EXPECT_EQ(sn.pixels_shaded, s1.pixels_shaded) << what;
    }
  }
}

// After its first frame a banded frame deals the tile rows by what they cost in the frame before
// (BandRows), not in turn, so the rows of a band change from frame to frame and are often next to
// each other: a triangle must still reach every band with a row of its box once (cull_for_bands).
// One renderer per configuration draws a turning model frame after frame, and every frame must
// match the one-thread frame: bytes, triangle fates and bin entries. (spot close up has triangles
// over several rows, dealt to the bands in any pattern.)
TEST_P(BackendBitExact, BandedFramesDealtByCostMatchOneThread) {
  const Backend b = GetParam();
  const int frames = quick_mode() ? 3 : 8;
  for (const char* name : {"spot-console", "spot-close", "bunny-1080p"}) {
    const bool close = std::string(name) == "spot-close";
    const SceneSpec spec = reduced(*find_scene(close ? "spot-console" : name));
    for (const int threads : {2, 3, 4}) {
      for (const int tile : {16, 32}) {
        Renderer one(RendererConfig{Backend::Scalar, 1, tile}), banded(RendererConfig{b, threads, tile});
        Framebuffer ref(spec.width, spec.height), got(spec.width, spec.height);
        for (int frame = 0; frame < frames; ++frame) {
          Scene scene = builder().build(spec, 11 * frame);
          if (close) scene.camera.look_at({0.0f, 0.1f, 0.6f}, {0.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f});
          RenderSettings st;
          st.shading = spec.shading;
          FrameStats s1, sn;
          one.render(scene, st, ref, &s1);
          banded.render(scene, st, got, &sn);
          const std::string what = std::string(name) + ", " + backend_name(b) + ", " + std::to_string(threads) +
                                   " threads, tile " + std::to_string(tile) + ", frame " + std::to_string(frame);
          EXPECT_TRUE(compare_frames(ref, got).describe().empty()) << what;
          expect_same_triangle_fates(sn, s1, what);
          EXPECT_EQ(sn.bin_entries, s1.bin_entries) << what;
          if (HasFailure()) return;
        }
      }
    }
  }
}

TEST_P(BackendBitExact, DeterministicAcrossRunsAndThreads) {
  const Backend b = GetParam();
  SceneSpec spec = *find_scene("bunny-1080p");
  spec.width = 960;
  spec.height = 540;
  const Scene scene = builder().build(spec, 42);
  RenderSettings st;
  Framebuffer fb(spec.width, spec.height);
  FrameStats s1, s1b, s2;
  Renderer one(RendererConfig{b, 1, 0});
  one.render(scene, st, fb, &s1);
  const uint64_t h1 = hash_frame(fb);
  fb.clear(0, 0.0f);
  one.render(scene, st, fb, &s1b);
  EXPECT_EQ(hash_frame(fb), h1) << backend_name(b) << ": the same frame rendered twice differs";
  Renderer two(RendererConfig{b, 2, 0});
  two.render(scene, st, fb, &s2);
  EXPECT_EQ(hash_frame(fb), h1) << backend_name(b) << ": 1 vs 2 threads differ";
  for (const FrameStats* s : {&s1b, &s2}) {
    EXPECT_EQ(s->drawn, s1.drawn);
    EXPECT_EQ(s->pixels_covered, s1.pixels_covered);
    EXPECT_EQ(s->pixels_shaded, s1.pixels_shaded);
  }
}

// ---------------------------------------------------------------------------------------------
// Translation invariance: attribute planes are relative to the triangle's bounding box, so moving
// a triangle by whole pixels (inside the frame) must move its pixels exactly, colour and depth.

// The tests' shared raster path (test_util.h: setup, binning, tile raster; Gouraud on the three
// varyings, so colour follows the attribute planes) on `b`, every triangle moved by whole pixels.
void raster_with(Backend b, Framebuffer& fb, const std::vector<test::TestTri>& tris, int tile, int32_t shift_x,
                 int32_t shift_y) {
  std::vector<test::TestTri> moved = tris;
  for (test::TestTri& t : moved) {
    for (int i = 0; i < 3; ++i) {
      t.x[i] += shift_x * kSubpixelOne;
      t.y[i] += shift_y * kSubpixelOne;
    }
  }
  test::RasterOptions o;
  o.tile_size = tile;
  o.gouraud = true;
  const Backend saved = test::test_backend();
  test::test_backend() = b;
  test::raster_triangles(fb, moved, o);
  test::test_backend() = saved;
}

TEST_P(BackendBitExact, WholePixelTranslationShiftsPixelsExactly) {
  const Backend b = GetParam();
  constexpr int W = 256, H = 192, kMaxShift = 40;
  std::mt19937 rng(1234);
  std::uniform_int_distribution<int32_t> coord_x(kSubpixelOne * 2, (W - kMaxShift - 2) * kSubpixelOne);
  std::uniform_int_distribution<int32_t> coord_y(kSubpixelOne * 2, (H - kMaxShift - 2) * kSubpixelOne);
  std::uniform_real_distribution<float> w(0.2f, 4.0f), v(0.0f, 1.0f);
  const int sets = quick_mode() ? 4 : 24;
  for (int set = 0; set < sets; ++set) {
    std::vector<test::TestTri> tris(1 + set % 5);
    for (test::TestTri& t : tris) {
      for (int i = 0; i < 3; ++i) {
        t.x[i] = coord_x(rng);
        t.y[i] = coord_y(rng);
        if (set % 3 == 0) {  // small ones too
          t.x[i] = t.x[0] + (t.x[i] - t.x[0]) / 16;
          t.y[i] = t.y[0] + (t.y[i] - t.y[0]) / 16;
        }
        t.inv_w[i] = 1.0f / w(rng);
        for (float& a : t.var[i]) a = v(rng);
      }
    }
    const int32_t sx = static_cast<int32_t>(rng() % kMaxShift), sy = static_cast<int32_t>(rng() % kMaxShift);
    for (int tile : {16, 64}) {
      Framebuffer a(W, H), moved(W, H);
      raster_with(b, a, tris, tile, 0, 0);
      raster_with(b, moved, tris, tile, sx, sy);
      std::string diff;
      for (int y = 0; y + sy < H && diff.empty(); ++y) {
        for (int x = 0; x + sx < W; ++x) {
          const uint32_t c0 = a.pixel(x, y), c1 = moved.pixel(x + sx, y + sy);
          const uint32_t d0 = float_bits(a.depth(x, y)), d1 = float_bits(moved.depth(x + sx, y + sy));
          if (c0 != c1 || d0 != d1) {
            diff = "pixel (" + std::to_string(x) + ", " + std::to_string(y) + ") colour " + hex(c0) + " depth " + hex(d0) +
                   " moved to (" + std::to_string(x + sx) + ", " + std::to_string(y + sy) + ") colour " + hex(c1) +
                   " depth " + hex(d1);
            break;
          }
        }
      }
      EXPECT_TRUE(diff.empty()) << backend_name(b) << ", tile " << tile << ", set " << set << ", shift (" << sx << ", "
                                << sy << "): " << diff;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Backend, BackendBitExact, ::testing::ValuesIn(kAllBackends), param_name);

}  // namespace
}  // namespace tr
