// The library's API given what a hand-built scene can hold and load_obj would never make: indices
// past the vertices, an instance without a model, a model without materials, a texture without
// texels, a moved-from framebuffer; and the renderer's configuration checked the same way wherever
// it is given. Each is dropped and counted, or refused with std::invalid_argument, never read or
// written out of bounds.
#include <gtest/gtest.h>

#include <cerrno>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "present/console_presenter.h"
#include "present/png_writer.h"
#include "renderer.h"
#include "scene/canonical_scenes.h"
#include "scene/mesh.h"
#include "scene/texture.h"
#include "test_util.h"

namespace tr {
namespace {

// A grid of n x n quads over the view of canonical_camera, facing it.
Model grid_model(int n) {
  std::vector<glm::vec3> positions;
  std::vector<uint32_t> indices;
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) positions.emplace_back(-1.0f + 2.0f * x / n, -1.0f + 2.0f * y / n, 0.0f);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const uint32_t a = static_cast<uint32_t>(y * (n + 1) + x), b = a + 1, c = a + static_cast<uint32_t>(n + 1), d = c + 1;
      indices.insert(indices.end(), {a, b, d, a, d, c});
    }
  return test::make_model(positions, indices);
}

Scene scene_of(const Model& m, int w, int h) {
  Scene s;
  s.camera = canonical_camera(w, h, Projection::Perspective);
  s.instances.push_back(ModelInstance{&m, {}, {}});
  return s;
}

// Triangles with an index past the vertices (just past, far past, the largest) are dropped and
// counted as invalid on every backend, banded (two threads) or not: the frame equals that of the
// mesh without them. (They had been read past the end of the vertex buffer, or crashed.)
TEST(HandBuilt, IndicesPastTheVerticesAreDroppedAsInvalid) {
  const Model clean = grid_model(20);
  Model bad = clean, without = clean;
  without.mesh.indices.clear();
  without.mesh.triangle_material.clear();
  const uint32_t n = static_cast<uint32_t>(clean.mesh.positions.size());
  const uint32_t past[] = {n, n + 5, 1u << 31, ~0u};
  int corrupted = 0;
  for (std::size_t t = 0; t < clean.mesh.triangle_count(); ++t) {
    if (t % 37 == 5) {
      bad.mesh.indices[3 * t + t % 3] = past[corrupted++ % 4];
    } else {
      without.mesh.indices.insert(without.mesh.indices.end(), &clean.mesh.indices[3 * t], &clean.mesh.indices[3 * t + 3]);
      without.mesh.triangle_material.push_back(0);
    }
  }
  ASSERT_GT(corrupted, 16);
  for (const Backend b : {Backend::Scalar, Backend::Sse41, Backend::Avx2, Backend::Avx512}) {
    if (!backend_supported(b)) continue;
    for (const int threads : {1, 2}) {
      Renderer r({b, threads, 0});
      Framebuffer want(96, 64), got(96, 64);
      FrameStats ws, gs;
      r.render(scene_of(without, 96, 64), RenderSettings{}, want, &ws);
      r.render(scene_of(bad, 96, 64), RenderSettings{}, got, &gs);
      const std::string what = std::string(backend_name(b)) + " x" + std::to_string(threads);
      std::string where;
      EXPECT_TRUE(test::same_buffers(got, want, &where)) << what << ": " << where;
      EXPECT_EQ(gs.dropped_invalid, ws.dropped_invalid + static_cast<uint64_t>(corrupted)) << what;
      EXPECT_EQ(gs.drawn, ws.drawn) << what;
      EXPECT_GT(gs.drawn, 0u) << what;
    }
  }
}

// A tilted plane through the view (z = y), far larger than it: every pixel is covered. Cut from
// clip positions rounded to floats, a triangle 1e8 across had its cut near the eye many clip
// units off, came out as a sliver of the wrong facing and was dropped as degenerate.
TEST(HandBuilt, AHugeTiltedTriangleCoversTheView) {
  for (const float b : {10.0f, 1e6f, 1e8f, 1e12f}) {
    const Model m = test::make_model({{-b, -b, -b}, {b, -b, -b}, {0, b, b}}, {0, 1, 2});
    RenderSettings rs;
    rs.cull = CullMode::None;
    rs.shading = ShadingMode::Unlit;
    Framebuffer fb(64, 64);
    FrameStats st;
    Renderer().render(scene_of(m, 64, 64), rs, fb, &st);
    const Scene s = scene_of(m, 64, 64);
    int covered = 0;
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x) covered += fb.pixel(x, y) != s.clear_color;
    EXPECT_EQ(covered, 64 * 64) << b << ": drawn " << st.drawn << ", degenerate " << st.dropped_degenerate;
  }
}

// A transform with a negative determinant reverses the triangles' winding on screen: the cull mode
// is swapped for it, and a face's normal (flat shading) still points out. The grid is symmetric
// about x = 0, so mirrored in x it covers the same pixels with the same colours (its diagonals the
// other way). Before, back-face culling removed the whole mirrored grid.
TEST(HandBuilt, AMirroredInstanceIsCulledAndLitAsItsModel) {
  const Model m = grid_model(4);
  for (const ShadingMode mode : {ShadingMode::Unlit, ShadingMode::Flat, ShadingMode::Gouraud, ShadingMode::Phong}) {
    for (const CullMode cull : {CullMode::Back, CullMode::None}) {
      Framebuffer plain(64, 48), mirrored(64, 48);
      Scene s = scene_of(m, 64, 48);
      s.lights.directional.push_back({glm::vec3(0.2f, 0.1f, 1.0f), glm::vec3(1.0f), 0.8f});
      RenderSettings rs;
      rs.shading = mode;
      rs.cull = cull;
      Renderer r;
      FrameStats ps, ms;
      r.render(s, rs, plain, &ps);
      s.instances[0].transform.scale = glm::vec3(-1.0f, 1.0f, 1.0f);
      r.render(s, rs, mirrored, &ms);
      EXPECT_EQ(ms.drawn, ps.drawn) << int(mode) << " " << int(cull);
      int differ = 0;
      for (int y = 0; y < 48; ++y)
        for (int x = 0; x < 64; ++x) differ += plain.pixel(x, y) != mirrored.pixel(x, y);
      EXPECT_EQ(differ, 0) << "shading " << int(mode) << ", cull " << int(cull);
    }
  }
  // Front culling culls the mirrored grid's front faces: all of it.
  Scene s = scene_of(m, 64, 48);
  s.instances[0].transform.scale = glm::vec3(1.0f, -1.0f, 1.0f);
  RenderSettings rs;
  rs.cull = CullMode::Front;
  Framebuffer fb(64, 48);
  FrameStats st;
  Renderer().render(s, rs, fb, &st);
  EXPECT_EQ(st.drawn, 0u);
  EXPECT_EQ(st.culled_backface, m.mesh.triangle_count());
}

// What cannot be drawn is refused with std::invalid_argument naming it; an instance without a model
// draws nothing (banded or not). These had crashed.
TEST(HandBuilt, UnusableScenesAreRefused) {
  const Model good = grid_model(2);
  for (const int threads : {1, 2}) {
    Renderer r({Backend::Scalar, threads, 0});
    Framebuffer fb(64, 48);
    Scene s = scene_of(good, 64, 48);
    s.instances.emplace_back();  // no model
    FrameStats st;
    r.render(s, RenderSettings{}, fb, &st);
    EXPECT_EQ(st.drawn, good.mesh.triangle_count());

    Model bare = good;
    bare.materials.clear();
    EXPECT_THROW(r.render(scene_of(bare, 64, 48), RenderSettings{}, fb), std::invalid_argument);
    Model hollow = good;
    auto tex = std::make_shared<Texture>();
    tex->width = 4;
    tex->height = 4;
    tex->texels.assign(15, 0u);  // one short
    hollow.materials[0].texture = tex;
    try {
      r.render(scene_of(hollow, 64, 48), RenderSettings{}, fb);
      ADD_FAILURE() << "a texture short of texels was drawn";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("4 x 4 but holds 15 texels"), std::string::npos) << e.what();
    }
    for (const auto& [w, h] : {std::pair{-4, -4}, std::pair{0, 5}}) {
      auto odd = std::make_shared<Texture>();
      odd->width = w;
      odd->height = h;
      Model shapeless = good;
      shapeless.materials[0].texture = odd;
      EXPECT_THROW(r.render(scene_of(shapeless, 64, 48), RenderSettings{}, fb), std::invalid_argument) << w << " x " << h;
    }
    // A material override stands in for missing materials.
    Scene o = scene_of(bare, 64, 48);
    o.instances[0].material_override = Material{};
    r.render(o, RenderSettings{}, fb, &st);
    EXPECT_EQ(st.drawn, good.mesh.triangle_count());
  }
  // A framebuffer without a size: default-constructed, or moved from (it had kept its size without
  // its buffers).
  Renderer r;
  Framebuffer none;
  EXPECT_THROW(r.render(scene_of(good, 64, 48), RenderSettings{}, none), std::invalid_argument);
  Framebuffer a(64, 48);
  Framebuffer b(std::move(a));
  EXPECT_EQ(a.width(), 0);
  EXPECT_EQ(a.height(), 0);
  EXPECT_EQ(a.view().pixels, nullptr);
  EXPECT_THROW(r.render(scene_of(good, 64, 48), RenderSettings{}, a), std::invalid_argument);
  r.render(scene_of(good, 64, 48), RenderSettings{}, b);
  Framebuffer c;
  c = std::move(b);
  EXPECT_EQ(b.width(), 0);
  EXPECT_EQ(c.width(), 64);
}

// An image too large for the PNG encoder's int sizes is refused before a pixel is read (the row
// size 4 * width had been formed in int: undefined past 2^29 pixels a row).
TEST(HandBuilt, APngTooLargeToEncodeIsRefused) {
  const uint32_t one = 0;
  for (const auto& [w, h] : {std::pair{1 << 29, 1}, std::pair{1 << 16, 1 << 13}}) {
    const ImageView huge{&one, w, h, w};
    try {
      write_png("/dev/null", huge);
      ADD_FAILURE() << w << "x" << h << " was encoded";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("cannot write PNG of " + std::to_string(w) + "x" + std::to_string(h)),
                std::string::npos) << e.what();
    }
  }
}

// The renderer's configuration is checked the same way by the constructor and the setters, and the
// thread count has a limit (100,000 threads had exhausted memory).
TEST(HandBuilt, ConfigurationIsCheckedWhereverItIsGiven) {
  EXPECT_THROW(Renderer({Backend::Scalar, -5, 0}), std::invalid_argument);
  EXPECT_THROW(Renderer({Backend::Scalar, kMaxThreads + 1, 0}), std::invalid_argument);
  EXPECT_THROW(Renderer({Backend::Scalar, 0, 48}), std::invalid_argument);
  EXPECT_THROW(Renderer({Backend::Scalar, 0, -64}), std::invalid_argument);
  Renderer r({Backend::Scalar, 3, 32});
  EXPECT_EQ(r.threads(), 3);
  EXPECT_EQ(r.tile_size_for(640, 480), 32);
  EXPECT_THROW(r.set_threads(100000), std::invalid_argument);
  EXPECT_THROW(r.set_tile_size(48), std::invalid_argument);
  EXPECT_THROW(r.set_backend(static_cast<Backend>(7)), std::invalid_argument);
  EXPECT_EQ(r.threads(), 3);
  EXPECT_EQ(r.tile_size_for(640, 480), 32);
  // Enums cast from numbers that name none of their values (the backends had drawn ShadingMode(9)
  // differently).
  const Model m = grid_model(2);
  Framebuffer fb(64, 48);
  RenderSettings bad;
  bad.shading = static_cast<ShadingMode>(9);
  EXPECT_THROW(r.render(scene_of(m, 64, 48), bad, fb), std::invalid_argument);
  bad = {};
  bad.primitives = static_cast<PrimitiveMode>(3);
  EXPECT_THROW(r.render(scene_of(m, 64, 48), bad, fb), std::invalid_argument);
  bad = {};
  bad.cull = static_cast<CullMode>(3);
  EXPECT_THROW(r.render(scene_of(m, 64, 48), bad, fb), std::invalid_argument);
  ConsolePresenter::Options po;
  po.color = static_cast<ColorMode>(2);
  EXPECT_THROW(ConsolePresenter{po}, std::invalid_argument);
  ConsolePresenter p;
  EXPECT_THROW(p.set_glyph(static_cast<Glyph>(2)), std::invalid_argument);
}

// The helpers a hand-built mesh meets: normals computed over triangles with an index past the
// vertices (skipped) and with a short `only` list; a console frame of an empty image (refused, as
// write_png refuses it; both had been read out of bounds).
TEST(HandBuilt, HelpersTakeWhatAHandBuiltMeshHolds) {
  Model m = grid_model(1);
  m.mesh.indices.insert(m.mesh.indices.end(), {0, 1, 99});
  const std::vector<bool> only = {true};
  m.mesh.normals.assign(m.mesh.positions.size(), glm::vec3(1, 0, 0));
  compute_vertex_normals(m.mesh, &only);
  EXPECT_EQ(m.mesh.normals[0], glm::vec3(0, 0, 1));
  EXPECT_EQ(m.mesh.normals[1], glm::vec3(1, 0, 0));
  compute_vertex_normals(m.mesh);
  for (const glm::vec3& n : m.mesh.normals) EXPECT_EQ(n, glm::vec3(0, 0, 1));
  ConsolePresenter p;
  EXPECT_THROW(p.encode(Framebuffer().view()), std::invalid_argument);
  EXPECT_THROW(p.present(Framebuffer().view(), -1), std::invalid_argument);
  // No descriptor is an error (EBADF), not a frame dropped for a slow terminal, to be tried again.
  Framebuffer fb(8, 4);
  EXPECT_EQ(p.present(fb.view(), -1), PresentResult::Error);
  EXPECT_EQ(p.last_errno(), EBADF);
}

// Overdraw counting asked for before the framebuffer has a size takes effect at the first resize
// (it had been lost).
TEST(HandBuilt, OverdrawAskedForBeforeTheSizeIsKept) {
  Framebuffer fb;
  fb.enable_overdraw(true);
  fb.resize(64, 48);
  ASSERT_TRUE(fb.overdraw_enabled());
  ASSERT_NE(fb.overdraw_row(0), nullptr);
  const Model m = grid_model(2);
  Renderer().render(scene_of(m, 64, 48), RenderSettings{}, fb);
  EXPECT_EQ(fb.overdraw(32, 24), 1u);
  fb.enable_overdraw(false);
  EXPECT_EQ(fb.overdraw_row(0), nullptr);
  EXPECT_EQ(fb.overdraw(32, 24), 0u);  // (it had read through null)
}

}  // namespace
}  // namespace tr
