// The scalar pipeline end to end: transforms, camera, clipping, perspective-correct attributes,
// depth, culling, orthographic depth, shading, and golden checks of the canonical scenes.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <gtest/gtest.h>

#include "pipeline/clip.h"
#include "pipeline/setup.h"
#include "renderer.h"
#include "scene/canonical_scenes.h"
#include "scene/procedural.h"
#include "scene/texture.h"
#include "test_util.h"

namespace tr {
namespace {

constexpr uint32_t kClear = pack_rgba(25, 25, 25);

Camera origin_camera(float fov = 90.0f, float aspect = 1.0f) {
  Camera c;
  c.look_at({0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, -1.0f}, {0.0f, 1.0f, 0.0f});
  c.set_perspective(fov, aspect, 0.1f, 100.0f);
  return c;
}

Scene scene_of(const Model& m, const Camera& cam) {
  Scene s;
  s.camera = cam;
  s.lights = canonical_lights();
  ModelInstance inst;
  inst.model = &m;
  s.instances.push_back(inst);
  return s;
}

RenderSettings settings(ShadingMode mode, CullMode cull) {
  RenderSettings s;
  s.shading = mode;
  s.cull = cull;
  return s;
}

FrameStats render(const Scene& scene, const RenderSettings& rs, Framebuffer& fb, int threads = 1, int tile = 16) {
  Renderer r(RendererConfig{Backend::Scalar, threads, tile});
  fb.enable_overdraw(true);
  FrameStats st;
  r.render(scene, rs, fb, &st);
  return st;
}

uint64_t triangles_accounted(const FrameStats& s) {
  return s.culled_instance + s.culled_backface + s.culled_outside + s.dropped_invalid + s.dropped_degenerate +
         s.dropped_empty + s.drawn;
}

int drawn_pixels(const Framebuffer& fb, uint32_t clear = kClear) {
  int n = 0;
  for (int y = 0; y < fb.height(); ++y)
    for (int x = 0; x < fb.width(); ++x) n += fb.pixel(x, y) != clear;
  return n;
}

// Ray through the pixel point (sx, sy) (pixels, y down) between the near and far planes.
struct Ray {
  glm::dvec3 o, d;  // o at the near plane, o + d at the far plane
};
Ray pixel_ray(const Camera& cam, int w, int h, double sx, double sy) {
  const glm::dmat4 inv = glm::inverse(glm::dmat4(cam.view_projection()));
  const double nx = sx / w * 2.0 - 1.0, ny = 1.0 - sy / h * 2.0;
  glm::dvec4 a = inv * glm::dvec4(nx, ny, -1.0, 1.0), b = inv * glm::dvec4(nx, ny, 1.0, 1.0);
  a /= a.w;
  b /= b.w;
  return {glm::dvec3(a), glm::dvec3(b) - glm::dvec3(a)};
}

// Moller-Trumbore, in double: hit parameter s in [0, 1] along the near..far segment.
bool ray_hits(const Ray& r, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  const glm::dvec3 e1 = b - a, e2 = c - a, p = glm::cross(r.d, e2);
  const double det = glm::dot(e1, p);
  if (std::abs(det) < 1e-15) return false;
  const glm::dvec3 t = r.o - a;
  const double u = glm::dot(t, p) / det;
  const glm::dvec3 q = glm::cross(t, e1);
  const double v = glm::dot(r.d, q) / det;
  const double s = glm::dot(e2, q) / det;
  return u >= 0 && v >= 0 && u + v <= 1 && s >= 0 && s <= 1;
}

// Each pixel's coverage count against a ray cast: where the rays through all four corners of a
// 0.8-pixel square around the centre hit (or all miss) the triangles, the count must be 1 (0).
void expect_matches_raycast(const Framebuffer& fb, const Camera& cam, const Model& m, const std::string& what,
                            bool expect_some = true) {
  int bad = 0, checked_in = 0;
  const auto& P = m.mesh.positions;
  const auto& I = m.mesh.indices;
  for (int y = 0; y < fb.height(); ++y)
    for (int x = 0; x < fb.width(); ++x) {
      int hits = 0;
      for (int k = 0; k < 4; ++k) {
        const Ray r = pixel_ray(cam, fb.width(), fb.height(), x + 0.1 + 0.8 * (k & 1), y + 0.1 + 0.8 * (k >> 1));
        bool hit = false;
        for (std::size_t t = 0; t + 2 < I.size(); t += 3)
          hit |= ray_hits(r, glm::dvec3(P[I[t]]), glm::dvec3(P[I[t + 1]]), glm::dvec3(P[I[t + 2]]));
        hits += hit;
      }
      if (hits != 0 && hits != 4) continue;
      checked_in += hits == 4;
      const uint32_t want = hits == 4 ? 1u : 0u;
      if (fb.overdraw(x, y) != want && ++bad <= 3)
        ADD_FAILURE() << what << ": pixel " << x << "," << y << " count " << fb.overdraw(x, y) << " expected " << want;
    }
  EXPECT_EQ(bad, 0) << what;
  if (expect_some) EXPECT_GT(checked_in, 0) << what;
  else EXPECT_EQ(checked_in, 0) << what;
}

// ---------------------------------------------------------------------------------------------
// Transforms and camera

TEST(PipelineTransform, SeedWorkedExample) {
  Transform xf;
  xf.scale = glm::vec3(0.5f);
  xf.rotation_deg = {0.0f, 45.0f, 0.0f};
  xf.translation = {0.0f, 0.0f, -5.0f};
  const glm::vec4 world = xf.matrix() * glm::vec4(1.0f, 1.0f, 1.0f, 1.0f);
  EXPECT_NEAR(world.x, 0.70711f, 1e-4f);
  EXPECT_NEAR(world.y, 0.5f, 1e-6f);
  EXPECT_NEAR(world.z, -5.0f, 1e-5f);
  const Camera cam = origin_camera(90.0f, 1.0f);
  const glm::vec4 clip = cam.view_projection() * world;
  EXPECT_NEAR(clip.x, 0.70711f, 1e-4f);
  EXPECT_NEAR(clip.y, 0.5f, 1e-5f);
  EXPECT_NEAR(clip.w, 5.0f, 1e-5f);
  EXPECT_NEAR(clip.z, 4.80981f, 1e-3f);  // (f + n) / (f - n) * 5 - 2fn / (f - n)
  const ProjectedVertex v = project_vertex(clip, Viewport{800, 600}, true);
  EXPECT_NEAR(v.inv_w, 0.2f, 1e-6f);
  EXPECT_FLOAT_EQ(v.depth, v.inv_w);
  // Screen (456.57, 270.0) in 24.8 fixed point: rounds to pixel (457, 270).
  EXPECT_NEAR(v.x / 256.0, 456.5685, 1.0 / 256.0);
  EXPECT_NEAR(v.y / 256.0, 270.0, 1.0 / 256.0);
  EXPECT_EQ((v.x + 128) >> 8, 457);
  EXPECT_EQ((v.y + 128) >> 8, 270);
}

// Angles a whole turn apart, either side of zero, give the same matrix bit for bit (fmod alone kept
// -350 apart from 10).
TEST(PipelineTransform, AnglesAWholeTurnApartGiveTheSameMatrix) {
  auto matrix = [](glm::vec3 deg) {
    Transform xf;
    xf.rotation_deg = deg;
    xf.scale = glm::vec3(0.75f);
    return xf.matrix();
  };
  const std::pair<glm::vec3, glm::vec3> same[] = {
      {{10, 0, 0}, {-350, 0, 0}},  {{0, 350, 0}, {0, -10, 0}},        {{0, 0, 0}, {0, 0, -720}},
      {{1.5f, 0, 0}, {-358.5f, 0, 0}}, {{0, 90, 45}, {0, 36090, -315}}, {{0, 0, 0}, {-360, 360, 0}},
  };
  for (const auto& [a, b] : same) {
    const glm::mat4 ma = matrix(a), mb = matrix(b);
    EXPECT_EQ(std::memcmp(&ma, &mb, sizeof ma), 0) << a.x << "," << a.y << "," << a.z << " against " << b.x << "," << b.y << "," << b.z;
  }
  // A remainder whose turn rounds to 360 itself is a rotation by 0.
  const glm::mat4 tiny = matrix({-1e-6f, 0, 0}), none = matrix({0, 0, 0});
  EXPECT_EQ(std::memcmp(&tiny, &none, sizeof tiny), 0);
}

TEST(PipelineCamera, CanonicalFrustumPlanes) {
  const Camera cam = canonical_camera(1920, 1080, Projection::Perspective);
  const auto& p = cam.frustum_planes();  // left, right, bottom, top, near, far
  auto dist = [&](int i, glm::vec3 q) { return glm::dot(glm::vec3(p[i]), q) + p[i].w; };
  for (const auto& pl : p) EXPECT_NEAR(glm::length(glm::vec3(pl)), 1.0f, 1e-5f);
  // Near at z = 2.4 facing -Z, far at z = -97.5 facing +Z.
  EXPECT_NEAR(p[4].z, -1.0f, 1e-5f);
  EXPECT_NEAR(dist(4, {0, 0, 2.4f}), 0.0f, 1e-4f);
  EXPECT_NEAR(p[5].z, 1.0f, 1e-5f);
  EXPECT_NEAR(dist(5, {0, 0, -97.5f}), 0.0f, 1e-2f);
  // Top plane through the eye, 30 degrees above the axis; right plane at atan(tan 30 * 16/9).
  EXPECT_NEAR(dist(3, {0.0f, std::tan(glm::radians(30.0f)) * 2.5f, 0.0f}), 0.0f, 1e-4f);
  EXPECT_NEAR(dist(1, {std::tan(glm::radians(30.0f)) * 16.0f / 9.0f * 2.5f, 0.0f, 0.0f}), 0.0f, 1e-4f);
  auto inside = [&](glm::vec3 q) {
    for (int i = 0; i < 6; ++i)
      if (dist(i, q) < 0) return false;
    return true;
  };
  EXPECT_TRUE(inside({0, 0, 0}));
  EXPECT_TRUE(inside({1.5f, 0.8f, 0}));
  EXPECT_FALSE(inside({0, 0, 3}));     // behind the eye
  EXPECT_FALSE(inside({0, 0, 2.45f}));  // between eye and near plane
  EXPECT_FALSE(inside({3, 0, 0}));     // right of the frustum at this depth
  EXPECT_FALSE(inside({0, 1.6f, 0}));  // above
  EXPECT_FALSE(inside({0, 0, -200}));  // beyond far
}

TEST(PipelineCamera, CachedMatricesFollowChanges) {
  Camera cam = canonical_camera(640, 480, Projection::Perspective);
  const glm::mat4 persp = cam.view_projection();
  cam.set_projection(Projection::Orthographic);
  EXPECT_EQ(cam.projection_kind(), Projection::Orthographic);
  const glm::mat4 ortho = cam.view_projection();
  EXPECT_NE(persp, ortho);
  EXPECT_FLOAT_EQ(ortho[3][3], 1.0f);  // no perspective divide
  EXPECT_FLOAT_EQ(ortho[2][3], 0.0f);
  cam.set_projection(Projection::Perspective);
  EXPECT_EQ(cam.view_projection(), persp);
  cam.set_aspect(2.0f);
  EXPECT_NE(cam.view_projection(), persp);
  cam.look_at({0, 0, 5}, {0, 0, 0}, {0, 1, 0});
  const glm::vec4 c = cam.view_projection() * glm::vec4(0, 0, 0, 1);
  EXPECT_NEAR(c.w, 5.0f, 1e-5f);  // moved camera seen in the cached matrix
}

// ---------------------------------------------------------------------------------------------
// Clipping

TEST(PipelineClipping, VerticesBehindTheNearPlane) {
  const Camera cam = origin_camera();
  struct Case {
    const char* name;
    std::vector<glm::vec3> v;
    uint64_t clipped, culled_outside, drawn;
  };
  const std::vector<Case> cases = {
      {"0 behind", {{-1, -1, -2}, {1, -1, -2}, {0, 1, -2}}, 0, 0, 1},
      {"1 behind", {{-1, -1, -2}, {1, -1, -2}, {0, 1, 1}}, 1, 0, 1},
      {"2 behind", {{-1, -1, -2}, {1, -1, 1}, {0, 1, 1}}, 1, 0, 1},
      // All three between the eye and the near plane, wide enough that the instance is not culled.
      {"3 behind", {{-10, -10, 0.05f}, {10, -10, 0.05f}, {0, 10, 0.05f}}, 0, 1, 0},
  };
  for (const Case& c : cases) {
    const Model m = test::make_model(c.v, {0, 1, 2});
    Framebuffer fb(64, 64);
    const FrameStats st = render(scene_of(m, cam), settings(ShadingMode::Unlit, CullMode::None), fb);
    EXPECT_EQ(st.triangles_submitted, 1u) << c.name;
    EXPECT_EQ(st.culled_instance, 0u) << c.name;
    EXPECT_EQ(st.clipped, c.clipped) << c.name;
    EXPECT_EQ(st.culled_outside, c.culled_outside) << c.name;
    EXPECT_EQ(st.drawn, c.drawn) << c.name;
    EXPECT_EQ(triangles_accounted(st), 1u) << c.name;
    if (c.drawn) EXPECT_GT(st.pixels_shaded, 0u) << c.name;
    else EXPECT_EQ(drawn_pixels(fb), 0) << c.name;
    expect_matches_raycast(fb, cam, m, c.name, c.drawn != 0);
  }
}

TEST(PipelineClipping, CameraInsideTheSphereCoversTheFrame) {
  const Model sphere = make_uv_sphere(64, 32);
  Camera cam;
  cam.look_at({0, 0, 0}, {0.3f, 0.2f, -1.0f}, {0, 1, 0});
  cam.set_perspective(60.0f, 1.5f, 0.1f, 100.0f);
  for (CullMode cull : {CullMode::None, CullMode::Front}) {
    Framebuffer fb(96, 64);
    const FrameStats st = render(scene_of(sphere, cam), settings(ShadingMode::Phong, cull), fb);
    EXPECT_GT(st.culled_outside, 0u);  // the faces behind the eye
    EXPECT_EQ(triangles_accounted(st), st.triangles_submitted);
    int bad = 0;
    for (int y = 0; y < fb.height(); ++y)
      for (int x = 0; x < fb.width(); ++x)
        if (fb.overdraw(x, y) != 1u && ++bad <= 3)
          ADD_FAILURE() << "cull " << int(cull) << ": pixel " << x << "," << y << " count " << fb.overdraw(x, y);
    EXPECT_EQ(bad, 0);
  }
  // Seen from inside every face is a back face.
  Framebuffer fb(96, 64);
  const FrameStats st = render(scene_of(sphere, cam), settings(ShadingMode::Phong, CullMode::Back), fb);
  EXPECT_EQ(st.pixels_covered, 0u);
  EXPECT_EQ(drawn_pixels(fb), 0);
}

TEST(PipelineClipping, ClippedVaryingsAreLinearInT) {
  // Varyings that are affine functions of the clip position stay so at every clip point.
  auto f0 = [](const glm::vec4& p) { return 2.0f * p.x - p.z + 0.5f * p.w; };
  auto f1 = [](const glm::vec4& p) { return p.y + 3.0f; };
  auto make = [&](glm::vec4 p) {
    ClipVertex v{};
    v.pos = p;
    v.var[0] = f0(p);
    v.var[1] = f1(p);
    return v;
  };
  const GuardBand g = guard_band_for(64, 64);
  const std::vector<std::array<glm::vec4, 3>> tris = {
      {glm::vec4(-1, -1, 1.5f, 2), glm::vec4(1, -1, 1.5f, 2), glm::vec4(0, 1, -1.2f, -1)},  // 1 behind
      {glm::vec4(-1, -1, 1.5f, 2), glm::vec4(1, -1, -1.2f, -1), glm::vec4(0, 1, -1.2f, -1)},  // 2 behind
      {glm::vec4(-1, -1, 1.5f, 2), glm::vec4(1, -1, 1.5f, 2), glm::vec4(0, 1, 1.5f, 2)},  // none
  };
  const int expected_n[] = {4, 3, 3};
  for (std::size_t k = 0; k < tris.size(); ++k) {
    const auto& t = tris[k];
    uint32_t planes = 0;
    for (const auto& p : t) planes |= outcode(p, g);
    ClipVertex out[kMaxClipVertices];
    const int n = clip_triangle(make(t[0]), make(t[1]), make(t[2]), planes & kOutClip, g, 2, out);
    EXPECT_EQ(n, expected_n[k]) << k;
    for (int i = 0; i < n; ++i) {
      EXPECT_GE(out[i].pos.z + out[i].pos.w, -1e-5f) << k << " vertex " << i;
      EXPECT_NEAR(out[i].var[0], f0(out[i].pos), 1e-5f) << k << " vertex " << i;
      EXPECT_NEAR(out[i].var[1], f1(out[i].pos), 1e-5f) << k << " vertex " << i;
    }
  }
  // A shared edge is cut at bit-identical points from both triangles.
  const glm::vec4 a(-1, -1, 1.5f, 2), b(0.3f, 1, -1.2f, -1), c(1, -1, 1.5f, 2), d(-2, 1, 1.0f, 1.5f);
  ClipVertex o1[kMaxClipVertices], o2[kMaxClipVertices];
  const int n1 = clip_triangle(make(a), make(b), make(c), kOutNear, g, 2, o1);
  const int n2 = clip_triangle(make(b), make(a), make(d), kOutNear, g, 2, o2);
  int shared = 0;
  for (int i = 0; i < n1; ++i)
    for (int j = 0; j < n2; ++j) shared += o1[i].pos == o2[j].pos;
  EXPECT_GE(shared, 2);  // vertex a and the cut point on edge a-b
}

TEST(PipelineClipping, HugeTrianglesCoverTheFrameExactlyOnce) {
  const Camera cam = origin_camera(90.0f, 64.0f / 48.0f);
  // About 1e5 pixels across at 32 pixels per unit.
  const Model one = test::make_model({{-3000, -3000, -1}, {3000, -3000, -1}, {0, 3000, -1}}, {0, 1, 2});
  // Two that share a diagonal through the frame.
  const Model two = test::make_model({{-3000, -3000, -1}, {3000, -2990, -1.5f}, {2990, 3000, -2}, {-2990, 3000, -1}},
                                     {0, 1, 2, 0, 2, 3});
  // Far larger: cut in floats, the clipped vertices of a triangle 1e12 across were tens of
  // thousands of clip units off, and it covered half the frame.
  std::vector<Model> huge;
  for (const float k : {1e8f, 1e10f, 1e12f, 1e14f}) {
    huge.push_back(test::make_model({{-k, -k, -1}, {k, -k, -1}, {0, k, -1}}, {0, 1, 2}));
    huge.push_back(test::make_model({{-k, -k, -1}, {k, -0.999f * k, -1.5f}, {k, k, -2}, {-0.999f * k, k, -1}},
                                    {0, 1, 2, 0, 2, 3}));
  }
  std::vector<const Model*> models = {&one, &two};
  for (const Model& m : huge) models.push_back(&m);
  for (const Model* m : models) {
    Framebuffer fb(64, 48);
    const FrameStats st = render(scene_of(*m, cam), settings(ShadingMode::Unlit, CullMode::None), fb);
    EXPECT_EQ(st.clipped, m->mesh.triangle_count());
    EXPECT_EQ(st.drawn, m->mesh.triangle_count());
    int bad = 0;
    for (int y = 0; y < fb.height(); ++y)
      for (int x = 0; x < fb.width(); ++x)
        if (fb.overdraw(x, y) != 1u && ++bad <= 3)
          ADD_FAILURE() << m->mesh.triangle_count() << " triangles, " << m->mesh.positions[1].x << " across: pixel " << x
                        << "," << y << " count " << fb.overdraw(x, y);
    EXPECT_EQ(bad, 0) << m->mesh.positions[1].x;
  }
}

// Facing of clipped triangles comes from clip space; it must agree with the screen-space rule used
// for unclipped ones (counter-clockwise in the image is front).
TEST(PipelineClipping, ClippedTrianglesAreCulledByTheirImageWinding) {
  const Camera cam = origin_camera(90.0f, 64.0f / 48.0f);
  const std::vector<std::vector<glm::vec3>> ccw = {
      {{-3000, -3000, -1}, {3000, -3000, -1}, {0, 3000, -1}},  // guard band
      {{-1, -1, -2}, {1, -1, -2}, {0, 1, 1}},                  // near plane
      {{-1, -1, -2}, {1, -1, -2}, {0, 1, -2}},                 // not clipped
  };
  for (std::size_t k = 0; k < ccw.size(); ++k) {
    for (bool reverse : {false, true}) {
      const Model m = test::make_model(ccw[k], reverse ? std::vector<uint32_t>{0, 2, 1} : std::vector<uint32_t>{0, 1, 2});
      for (CullMode cull : {CullMode::Back, CullMode::Front}) {
        Framebuffer fb(64, 48);
        const FrameStats st = render(scene_of(m, cam), settings(ShadingMode::Unlit, cull), fb);
        const bool want = (cull == CullMode::Back) != reverse;
        EXPECT_EQ(st.drawn, want ? 1u : 0u) << "case " << k << " reversed " << reverse << " cull " << int(cull);
        EXPECT_EQ(st.culled_backface, want ? 0u : 1u) << "case " << k << " reversed " << reverse << " cull " << int(cull);
      }
    }
  }
}

TEST(PipelineClipping, NaNAndInfVerticesAreDroppedAndCounted) {
  const Camera cam = origin_camera();
  const float nan = std::nanf(""), inf = INFINITY;
  const std::vector<glm::vec3> pos = {{-1, -1, -2}, {1, -1, -2}, {0, 1, -2}, {nan, 0, -2}, {0, inf, -2}, {-inf, 0, -3}};
  const Model bad = test::make_model(pos, {0, 1, 2, 0, 3, 1, 4, 1, 2, 5, 0, 2, 3, 4, 5});
  const Model good = test::make_model({pos[0], pos[1], pos[2]}, {0, 1, 2});
  Framebuffer fb_bad(64, 64), fb_good(64, 64);
  const FrameStats st = render(scene_of(bad, cam), settings(ShadingMode::Phong, CullMode::None), fb_bad);
  render(scene_of(good, cam), settings(ShadingMode::Phong, CullMode::None), fb_good);
  EXPECT_EQ(st.triangles_submitted, 5u);
  EXPECT_EQ(st.dropped_invalid, 4u);
  EXPECT_EQ(st.drawn, 1u);
  EXPECT_EQ(triangles_accounted(st), 5u);
  std::string where;
  EXPECT_TRUE(test::same_buffers(fb_good, fb_bad, &where)) << where;
}

// ---------------------------------------------------------------------------------------------
// Perspective-correct attributes

TEST(PipelineInterpolation, PerspectiveCorrectUVOnARecedingFloor) {
  constexpr int N = 128, T = 64;
  auto tex = std::make_shared<Texture>();
  tex->width = tex->height = T;
  for (int ty = 0; ty < T; ++ty)
    for (int tx = 0; tx < T; ++tx) tex->texels.push_back(pack_rgba(tx * 4, ty * 4, 128));
  // Floor y = -1, x in [-2, 2], z from -1 to -21; u along x, v along depth.
  Model m = test::make_model({{-2, -1, -1}, {2, -1, -1}, {2, -1, -21}, {-2, -1, -21}}, {0, 1, 2, 0, 2, 3},
                             {{0, 0}, {1, 0}, {1, 1}, {0, 1}}, std::vector<glm::vec3>(4, glm::vec3(0, 1, 0)));
  m.materials[0].texture = tex;
  const Camera cam = origin_camera();
  Framebuffer fb(N, N);
  render(scene_of(m, cam), settings(ShadingMode::Unlit, CullMode::None), fb);

  // Screen positions of the corners, for the affine (wrong) answer.
  glm::dvec2 s[4];
  for (int i = 0; i < 4; ++i) {
    const glm::vec4 c = cam.view_projection() * glm::vec4(m.mesh.positions[i], 1.0f);
    s[i] = {(c.x / c.w * 0.5 + 0.5) * N, (0.5 - c.y / c.w * 0.5) * N};
  }
  auto affine_v = [&](double x, double y, double& v) {
    const int tri[2][3] = {{0, 1, 2}, {0, 2, 3}};
    for (const auto& t : tri) {
      const glm::dvec2 a = s[t[0]], b = s[t[1]], c = s[t[2]];
      const double det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
      const double l1 = ((x - a.x) * (c.y - a.y) - (c.x - a.x) * (y - a.y)) / det;
      const double l2 = ((b.x - a.x) * (y - a.y) - (x - a.x) * (b.y - a.y)) / det;
      if (l1 >= 0 && l2 >= 0 && l1 + l2 <= 1) {
        const double l0 = 1 - l1 - l2;
        v = l0 * m.mesh.uvs[t[0]].y + l1 * m.mesh.uvs[t[1]].y + l2 * m.mesh.uvs[t[2]].y;
        return true;
      }
    }
    return false;
  };

  int compared = 0, mismatches = 0;
  double max_affine_error = 0.0;  // in texels
  for (int y = 0; y < N; ++y)
    for (int x = 0; x < N; ++x) {
      const double ndx = (x + 0.5) / (N / 2) - 1.0, ndy = 1.0 - (y + 0.5) / (N / 2);
      if (ndy >= 0) continue;
      const double t = -1.0 / ndy;  // ray (ndx, ndy, -1) * t meets y = -1
      const double X = ndx * t;
      if (t < 1.0 || t > 21.0 || std::abs(X) > 2.0) continue;
      const double u = (X + 2.0) / 4.0, v = (t - 1.0) / 20.0;
      const double fu = u * T, fv = v * T;
      double av;
      if (affine_v(x + 0.5, y + 0.5, av)) max_affine_error = std::max(max_affine_error, std::abs(av * T - fv));
      // Skip centres within a hair of a texel boundary (float versus exact arithmetic).
      if (std::abs(fu - std::round(fu)) < 0.02 || std::abs(fv - std::round(fv)) < 0.02) continue;
      const int tx = std::min(T - 1, static_cast<int>(fu)), row = T - 1 - std::min(T - 1, static_cast<int>(fv));
      const uint32_t got = fb.pixel(x, y);
      ++compared;
      // Unlit textured: the texel itself, opaque.
      if (got != (tex->texel(tx, row) | 0xff000000u) && ++mismatches <= 5)
        ADD_FAILURE() << "pixel " << x << "," << y << ": texel (" << red_of(got) / 4 << ", " << green_of(got) / 4
                      << ") expected (" << tx << ", " << row << ")";
    }
  EXPECT_EQ(mismatches, 0);
  EXPECT_GT(compared, 2000);
  // The affine answer is many texels off somewhere: this test can tell the two apart.
  EXPECT_GT(max_affine_error, 5.0);
}

// ---------------------------------------------------------------------------------------------
// Depth, culling, orthographic

Model two_triangles(float z_first, float z_second) {
  Model m = test::make_model({{-1, -1, z_first}, {1, -1, z_first}, {0, 1, z_first},
                              {-0.8f, -0.9f, z_second}, {1.2f, -0.9f, z_second}, {0.1f, 1.1f, z_second}},
                             {0, 1, 2, 3, 4, 5});
  m.mesh.triangle_material = {0, 1};
  m.materials.resize(2);
  m.materials[0].diffuse = {1, 0, 0};
  m.materials[1].diffuse = {0, 0, 1};
  return m;
}

TEST(PipelineDepth, NearerWinsInBothOrdersAndTiesKeepTheFirst) {
  const Camera cam = origin_camera();
  const uint32_t red = pack_rgba(255, 0, 0), blue = pack_rgba(0, 0, 255);
  struct Case {
    float z0, z1;
    uint32_t centre;
  } cases[] = {{-2, -3, red}, {-3, -2, blue}, {-2, -2, red}};
  for (const Case& c : cases) {
    const Model m = two_triangles(c.z0, c.z1);
    Framebuffer fb(64, 64);
    const FrameStats st = render(scene_of(m, cam), settings(ShadingMode::Unlit, CullMode::None), fb);
    EXPECT_EQ(fb.pixel(32, 32), c.centre) << c.z0 << " " << c.z1;
    EXPECT_NEAR(fb.depth(32, 32), 1.0f / std::min(-c.z0, -c.z1), 1e-5f);  // 1/w of the nearer
    EXPECT_EQ(fb.overdraw(32, 32), 2u);
    // Hidden fragments drawn second are not written; a nearer second one overwrites everything.
    if (c.z1 > c.z0) EXPECT_EQ(st.pixels_shaded, st.pixels_covered);
    else EXPECT_LT(st.pixels_shaded, st.pixels_covered);
  }
  // Equal depth with the other submission order: the first drawn (now blue) stays.
  Model m = two_triangles(-2, -2);
  m.mesh.triangle_material = {1, 0};
  Framebuffer fb(64, 64);
  render(scene_of(m, cam), settings(ShadingMode::Unlit, CullMode::None), fb);
  EXPECT_EQ(fb.pixel(32, 32), blue);
}

TEST(PipelineCulling, BackFrontNoneForBothWindings) {
  const Camera cam = origin_camera();
  // Counter-clockwise seen by the camera (and so in the image): front.
  const std::vector<glm::vec3> v = {{-1, -1, -2}, {1, -1, -2}, {0, 1, -2}};
  const Model ccw = test::make_model(v, {0, 1, 2}), cw = test::make_model(v, {0, 2, 1});
  struct Case {
    const Model* m;
    CullMode cull;
    bool drawn;
  } cases[] = {{&ccw, CullMode::Back, true},  {&ccw, CullMode::Front, false}, {&ccw, CullMode::None, true},
               {&cw, CullMode::Back, false},  {&cw, CullMode::Front, true},   {&cw, CullMode::None, true}};
  for (const Case& c : cases) {
    Framebuffer fb(64, 64);
    const FrameStats st = render(scene_of(*c.m, cam), settings(ShadingMode::Unlit, c.cull), fb);
    const std::string what = std::string(c.m == &ccw ? "ccw" : "cw") + " cull " + std::to_string(int(c.cull));
    EXPECT_EQ(st.drawn, c.drawn ? 1u : 0u) << what;
    EXPECT_EQ(st.culled_backface, c.drawn ? 0u : 1u) << what;
    EXPECT_EQ(fb.pixel(32, 32) != kClear, c.drawn) << what;
  }
}

TEST(PipelineOrthographic, LinearDepthAndNoShrinking) {
  auto square = [](float z) {
    return test::make_model({{-0.5f, -0.5f, z}, {0.5f, -0.5f, z}, {0.5f, 0.5f, z}, {-0.5f, 0.5f, z}}, {0, 1, 2, 0, 2, 3});
  };
  const Model near_sq = square(0.0f), far_sq = square(-5.0f);
  for (Projection proj : {Projection::Orthographic, Projection::Perspective}) {
    const Camera cam = canonical_camera(96, 96, proj);
    Framebuffer a(96, 96), b(96, 96);
    render(scene_of(near_sq, cam), settings(ShadingMode::Unlit, CullMode::Back), a);
    render(scene_of(far_sq, cam), settings(ShadingMode::Unlit, CullMode::Back), b);
    const int na = drawn_pixels(a), nb = drawn_pixels(b);
    if (proj == Projection::Orthographic) {
      EXPECT_EQ(na, nb);
      // Height 2 * 2.5 * tan 30 = 2.887 over 96 px: the unit square is ~33 px on a side.
      EXPECT_NEAR(std::sqrt(double(na)), 96.0 / 2.8868, 1.5);
      const float n = 0.1f, f = 100.0f;
      EXPECT_NEAR(a.depth(48, 48), 1.0f - (2.5f - n) / (f - n), 1e-5f);
      EXPECT_NEAR(b.depth(48, 48), 1.0f - (7.5f - n) / (f - n), 1e-5f);
      EXPECT_GT(a.depth(48, 48), b.depth(48, 48));  // larger is closer
    } else {
      EXPECT_GT(na, 2 * nb);  // perspective: the far square is much smaller
      EXPECT_NEAR(a.depth(48, 48), 1.0f / 2.5f, 1e-5f);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Shading

uint32_t scenes_formula(const glm::vec3& base, const glm::vec3& normal) {
  const glm::vec3 l = glm::normalize(glm::vec3(1.0f, 1.0f, 1.0f));
  const float lambert = std::max(0.0f, glm::dot(glm::normalize(normal), l));
  const float k = 0.2f + 0.8f * lambert;
  auto ch = [&](float b) { return static_cast<uint32_t>(std::lround(std::clamp(b * k, 0.0f, 1.0f) * 255.0f)); };
  return pack_rgba(ch(base.x), ch(base.y), ch(base.z));
}

int max_channel_diff(uint32_t a, uint32_t b) {
  return std::max({std::abs(int(red_of(a)) - int(red_of(b))), std::abs(int(green_of(a)) - int(green_of(b))),
                   std::abs(int(blue_of(a)) - int(blue_of(b)))});
}

TEST(PipelineShading, PhongMatchesTheScenesFormula) {
  const glm::vec3 base(204.0f / 255.0f, 178.0f / 255.0f, 153.0f / 255.0f);
  // A quad facing the camera with normal +Z everywhere: the formula exactly, at every pixel.
  const Model quad = test::make_model({{-1, -1, -2}, {1, -1, -2.5f}, {1, 1, -3}, {-1, 1, -2.5f}}, {0, 1, 2, 0, 2, 3});
  Framebuffer fb(64, 64);
  render(scene_of(quad, origin_camera()), settings(ShadingMode::Phong, CullMode::Back), fb);
  const uint32_t want = scenes_formula(base, {0, 0, 1});
  EXPECT_EQ(want, pack_rgba(135, 118, 101));
  int drawn = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x)
      if (fb.pixel(x, y) != kClear) {
        ++drawn;
        EXPECT_EQ(fb.pixel(x, y), want) << x << "," << y;
      }
  EXPECT_GT(drawn, 300);

  // The sphere: where the normal faces the light the colour is the base; at the centre of the
  // image the normal is +Z. (Tessellated normals: one step of slack.)
  const Model sphere = make_uv_sphere(256, 128);
  Scene s = scene_of(sphere, canonical_camera(200, 200, Projection::Perspective));
  s.instances[0].material_override = Material{};
  Framebuffer sf(200, 200);
  render(s, settings(ShadingMode::Phong, CullMode::Back), sf, 2, 32);
  const glm::vec3 l = glm::normalize(glm::vec3(1, 1, 1));
  const glm::vec4 c = s.camera.view_projection() * glm::vec4(l, 1.0f);
  const int lx = static_cast<int>((c.x / c.w * 0.5f + 0.5f) * 200), ly = static_cast<int>((0.5f - c.y / c.w * 0.5f) * 200);
  EXPECT_LE(max_channel_diff(sf.pixel(lx, ly), pack_rgba(204, 178, 153)), 1) << lx << "," << ly;
  EXPECT_LE(max_channel_diff(sf.pixel(100, 100), want), 1);
}

TEST(PipelineShading, FlatIsOneColourPerFaceAndGouraudDiffersFromPhong) {
  const glm::vec3 base(204.0f / 255.0f, 178.0f / 255.0f, 153.0f / 255.0f);
  const std::vector<glm::vec3> v = {{-1, -1, -2}, {1, -1, -3}, {0, 1, -2.5f}};
  const Model tri = test::make_model(v, {0, 1, 2}, {}, {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}});
  const Camera cam = origin_camera();
  auto colours = [](const Framebuffer& fb) {
    std::set<uint32_t> c;
    for (int y = 0; y < fb.height(); ++y)
      for (int x = 0; x < fb.width(); ++x)
        if (fb.pixel(x, y) != kClear) c.insert(fb.pixel(x, y));
    return c;
  };
  Framebuffer flat(64, 64), phong(64, 64);
  render(scene_of(tri, cam), settings(ShadingMode::Flat, CullMode::Back), flat);
  render(scene_of(tri, cam), settings(ShadingMode::Phong, CullMode::Back), phong);
  const auto fc = colours(flat);
  ASSERT_EQ(fc.size(), 1u);
  EXPECT_LE(max_channel_diff(*fc.begin(), scenes_formula(base, glm::cross(v[1] - v[0], v[2] - v[0]))), 1);
  EXPECT_GT(colours(phong).size(), 20u);  // the vertex normals differ: Phong varies across the face

  const Model sphere = make_uv_sphere(24, 12);
  Scene s = scene_of(sphere, canonical_camera(128, 96, Projection::Perspective));
  s.instances[0].material_override = Material{};
  Framebuffer g(128, 96), p(128, 96), f(128, 96);
  render(s, settings(ShadingMode::Gouraud, CullMode::Back), g);
  render(s, settings(ShadingMode::Phong, CullMode::Back), p);
  const FrameStats fst = render(s, settings(ShadingMode::Flat, CullMode::Back), f);
  int differ = 0, far_off = 0;
  for (int y = 0; y < 96; ++y)
    for (int x = 0; x < 128; ++x) {
      const int d = max_channel_diff(g.pixel(x, y), p.pixel(x, y));
      differ += d > 0;
      far_off += d > 40;
    }
  EXPECT_GT(differ, 100);
  EXPECT_EQ(far_off, 0);
  EXPECT_LE(colours(f).size(), fst.drawn);  // at most one colour per drawn face
  EXPECT_GT(colours(f).size(), 20u);
}

// ---------------------------------------------------------------------------------------------
// Canonical scenes

SceneBuilder& builder() {
  static SceneBuilder b;
  return b;
}

// The SCENES.md checker texel at (u, v): v = 0 is the bottom row of the image.
bool checker_dark(double u, double v) {
  const int tx = std::clamp(static_cast<int>(std::floor(u * 256)), 0, 255);
  const int row = 255 - std::clamp(static_cast<int>(std::floor(v * 256)), 0, 255);
  return ((tx / 32 + row / 32) % 2) != 0;
}

// A 1920x1080 canonical scene's frame on the scalar reference, with the checks every one of them
// passes: all its triangles submitted, the model at the centre, the clear colour in the corners.
void render_1080p_frame(const char* name, int frame, uint64_t triangles, Framebuffer& fb) {
  const Scene scene = builder().build(*find_scene(name), frame);
  Renderer r(RendererConfig{Backend::Scalar, 2, 0});
  FrameStats st;
  r.render(scene, settings(ShadingMode::Phong, CullMode::Back), fb, &st);
  EXPECT_EQ(st.triangles_submitted, triangles);
  EXPECT_NE(fb.pixel(960, 540), kClear);
  for (auto [x, y] : {std::pair{0, 0}, {1919, 0}, {0, 1079}, {1919, 1079}}) EXPECT_EQ(fb.pixel(x, y), kClear);
}

TEST(PipelineCanonicalScenes, Spot1080pFrame30Golden) {
  Framebuffer fb(1920, 1080);
  render_1080p_frame("spot-1080p", 30, 5856, fb);
  const int drawn = drawn_pixels(fb);
  EXPECT_GT(drawn, 150000);
  EXPECT_LT(drawn, 200000);
  // Not mirrored: seen from behind and turned 30 degrees, the cow's head (orange horns) is left of
  // the centre and in the upper half.
  double hx = 0, hy = 0;
  int horns = 0;
  for (int y = 0; y < 1080; ++y)
    for (int x = 0; x < 1920; ++x) {
      const uint32_t c = fb.pixel(x, y);
      if (int(red_of(c)) > int(green_of(c)) + 40 && int(red_of(c)) > int(blue_of(c)) + 60) hx += x, hy += y, ++horns;
    }
  ASSERT_GT(horns, 500);
  EXPECT_LT(hx / horns, 940.0);
  EXPECT_LT(hy / horns, 400.0);
  // The colour buffer's FNV-1a hash. It must only change together with an intended change to the
  // rendering rules (coverage, interpolation, shading, texture sampling or the scene definition).
  const uint64_t hash = test::fnv1a_color(fb);
  std::printf("spot-1080p frame 30: %d drawn pixels, FNV-1a %016llx\n", drawn, (unsigned long long)hash);
  EXPECT_EQ(hash, 0x2ec0eeedd8e7a2e6ull);
}

TEST(PipelineCanonicalScenes, Bunny1080pFrame0IsNotMirrored) {
  Framebuffer fb(1920, 1080);
  render_1080p_frame("bunny-1080p", 0, 69451, fb);
  int left = 0, right = 0, top = 0, bottom = 0;
  for (int y = 0; y < 1080; ++y)
    for (int x = 0; x < 1920; ++x)
      if (fb.pixel(x, y) != kClear) (x < 960 ? left : right)++, (y < 540 ? top : bottom)++;
  std::printf("bunny-1080p frame 0: left %d right %d top %d bottom %d\n", left, right, top, bottom);
  EXPECT_GT(left + right, 200000);
  EXPECT_LT(left + right, 260000);
  // Frame 0 shows the bunny's classic view: head and ears on the left, facing left, the body
  // towards the bottom right. A mirrored image would put more of it on the right; an upside-down
  // one more of it at the top.
  EXPECT_GT(left, right * 1.2);
  EXPECT_GT(bottom, top * 1.8);
}

TEST(PipelineCanonicalScenes, Quads64TexelsFollowTheAnalyticUV) {
  SceneSpec spec = *find_scene("quads-64");
  spec.width = 480, spec.height = 270;
  const Scene scene = builder().build(spec, 0);
  Framebuffer fb(480, 270);
  fb.enable_overdraw(true);
  Renderer r(RendererConfig{Backend::Scalar, 2, 0});
  FrameStats st;
  r.render(scene, settings(spec.shading, CullMode::Back), fb, &st);
  EXPECT_EQ(st.triangles_submitted, 128u);
  EXPECT_EQ(st.pixels_shaded, st.pixels_covered);  // back to front: every fragment passes
  // The nearest quad (z = -0.5) fills the frame.
  const double half_h = 0.5 * std::tan(glm::radians(30.0)), half_w = half_h * 480.0 / 270.0;
  const uint32_t dark = pack_rgba(64, 64, 64), light = pack_rgba(255, 255, 255);
  int checked = 0;
  for (int y = 0; y < 270; y += 7)
    for (int x = 0; x < 480; x += 7) {
      const double X = ((x + 0.5) / 240.0 - 1.0) * half_w, Y = (1.0 - (y + 0.5) / 135.0) * half_h;
      const double u = (X + 1.6) / 3.2, v = (Y + 0.9) / 1.8;
      const double fu = u * 256 / 32, fv = v * 256 / 32;
      if (std::abs(fu - std::round(fu)) < 0.05 || std::abs(fv - std::round(fv)) < 0.05) continue;
      ++checked;
      EXPECT_EQ(fb.pixel(x, y), checker_dark(u, v) ? dark : light) << x << "," << y;
    }
  EXPECT_GT(checked, 1500);
  // SCENES.md: UV (0, 0) falls on a dark square; the image's bottom left shows the same square.
  EXPECT_TRUE(checker_dark(0.0, 0.0));
  EXPECT_EQ(fb.pixel(0, 269), checker_dark((-half_w + 1.6) / 3.2, (-half_h + 0.9) / 1.8) ? dark : light);
}

TEST(PipelineCanonicalScenes, SameBytesForAnyThreadCountAndTileSize) {
  const Scene scene = builder().build(*find_scene("spot-console"), 45);
  Framebuffer ref(240, 134);
  render(scene, settings(ShadingMode::Phong, CullMode::Back), ref, 1, 16);
  for (auto [threads, tile] : {std::pair{2, 32}, {2, 64}, {3, 128}, {1, 0}}) {
    Framebuffer fb(240, 134);
    render(scene, settings(ShadingMode::Phong, CullMode::Back), fb, threads, tile);
    std::string where;
    EXPECT_TRUE(test::same_buffers(ref, fb, &where)) << threads << " threads, tile " << tile << ": " << where;
  }
}

// Frame k is the model turned k degrees, so frames 360 apart are the same picture, byte for byte
// (the angle had been k as a float: frame 36010 differed from frame 10 in 22 pixels; past 2^24 the
// float was another frame: 33554530, 10 degrees, turned as 33554528, 8). -350 is 10 as well.
TEST(PipelineCanonicalScenes, FramesAWholeTurnApartAreTheSame) {
  Framebuffer ref(240, 134);
  render(builder().build(*find_scene("spot-console"), 10), settings(ShadingMode::Phong, CullMode::Back), ref, 1, 0);
  for (const int frame : {370, 36010, 1000090, 33554530, -350}) {
    Framebuffer fb(240, 134);
    render(builder().build(*find_scene("spot-console"), frame), settings(ShadingMode::Phong, CullMode::Back), fb, 1, 0);
    std::string where;
    EXPECT_TRUE(test::same_buffers(ref, fb, &where)) << "frame " << frame << ": " << where;
  }
}

TEST(PipelineCanonicalScenes, AllFiveRenderWithPlausibleStats) {
  const uint64_t triangles[] = {69451, 5856, 5856, 1048576, 128};
  int i = 0;
  for (SceneSpec spec : canonical_scenes()) {
    SCOPED_TRACE(spec.name);
    if (spec.width > 480) spec.width = 480, spec.height = 270;
    const Scene scene = builder().build(spec, 15);
    Framebuffer fb(spec.width, spec.height);
    Renderer r(RendererConfig{Backend::Scalar, 2, 0});
    FrameStats st;
    r.render(scene, settings(spec.shading, CullMode::Back), fb, &st);
    EXPECT_EQ(st.triangles_submitted, triangles[i++]);
    EXPECT_EQ(triangles_accounted(st), st.triangles_submitted);
    EXPECT_GT(st.drawn, 0u);
    EXPECT_GT(st.pixels_shaded, 0u);
    EXPECT_LE(st.pixels_shaded, st.pixels_covered);
    EXPECT_EQ(st.dropped_invalid, 0u);
    EXPECT_EQ(st.culled_instance, 0u);
    EXPECT_GT(drawn_pixels(fb), spec.width * spec.height / 20);
    EXPECT_NE(fb.pixel(spec.width / 2, spec.height / 2), kClear);
    if (spec.name != "quads-64") {
      EXPECT_GT(st.culled_backface, st.triangles_submitted / 4);  // a closed model: about half
      EXPECT_EQ(fb.pixel(0, 0), kClear);
    }
  }
}

}  // namespace
}  // namespace tr
