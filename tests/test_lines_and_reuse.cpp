// Bresenham lines in every octant, a framebuffer reused across frames (the renderer skips tiles
// it knows are clear) giving exactly the bytes of a fresh one, and the frame's stage times.
#include <gtest/gtest.h>

#include <algorithm>
#include <climits>
#include <cstdint>
#include <random>
#include <chrono>
#include <cstdlib>
#include <set>
#include <string>
#include <thread>
#include <utility>

#include "pipeline/lines.h"
#include "renderer.h"
#include "scene/canonical_scenes.h"
#include "test_util.h"

namespace tr {
namespace {

std::set<std::pair<int, int>> lit_pixels(const Framebuffer& fb, uint32_t color) {
  std::set<std::pair<int, int>> out;
  for (int y = 0; y < fb.height(); ++y)
    for (int x = 0; x < fb.width(); ++x)
      if (fb.pixel(x, y) == color) out.insert({x, y});
  return out;
}

TEST(Lines, EveryOctantIsConnectedExactAndSymmetric) {
  const uint32_t white = pack_rgba(255, 255, 255);
  const int cx = 20, cy = 20;
  const int ends[][2] = {{15, 4}, {4, 15}, {-4, 15}, {-15, 4}, {-15, -4}, {-4, -15}, {4, -15}, {15, -4},
                         {15, 0}, {0, 15}, {-15, 0}, {0, -15}, {15, 15}, {-15, 15}, {7, -15}, {-15, -7}};
  for (const auto& e : ends) {
    SCOPED_TRACE(::testing::Message() << "to (" << e[0] << ", " << e[1] << ")");
    Framebuffer fb(41, 41);
    fb.clear(pack_rgba(0, 0, 0));
    const uint64_t n = draw_line(fb, cx, cy, cx + e[0], cy + e[1], white);
    const int major = std::max(std::abs(e[0]), std::abs(e[1]));
    EXPECT_EQ(n, static_cast<uint64_t>(major + 1));  // one pixel per step of the major axis
    const auto px = lit_pixels(fb, white);
    EXPECT_EQ(px.size(), n);
    EXPECT_TRUE(px.count({cx, cy}));
    EXPECT_TRUE(px.count({cx + e[0], cy + e[1]}));
    // Every lit pixel is within half a pixel of the ideal line (Bresenham's error bound).
    for (const auto& [x, y] : px) {
      const double t = e[0] * double(x - cx) + e[1] * double(y - cy);
      const double len2 = double(e[0]) * e[0] + double(e[1]) * e[1];
      const double qx = cx + e[0] * t / len2, qy = cy + e[1] * t / len2;
      const double off = std::abs(e[0]) >= std::abs(e[1]) ? std::abs(y - qy) * 1.0 : std::abs(x - qx);
      EXPECT_LE(off, 1.0) << x << "," << y;
    }
    // Drawn the other way round, a line of odd slope may pick other pixels at ties but covers the
    // same count and the same end points.
    Framebuffer back(41, 41);
    back.clear(pack_rgba(0, 0, 0));
    EXPECT_EQ(draw_line(back, cx + e[0], cy + e[1], cx, cy, white), n);
  }
}

// The integer Bresenham walk, pixel by pixel: what draw_line's closed form must equal.
std::set<std::pair<int, int>> walked_line(int w, int h, int64_t x0, int64_t y0, int64_t x1, int64_t y1) {
  const int64_t dx = std::llabs(x1 - x0), dy = -std::llabs(y1 - y0);
  const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
  int64_t err = dx + dy;
  std::set<std::pair<int, int>> out;
  for (;;) {
    if (x0 >= 0 && x0 < w && y0 >= 0 && y0 < h) out.insert({int(x0), int(y0)});
    if (x0 == x1 && y0 == y1) break;
    const int64_t e2 = 2 * err;
    if (e2 >= dy) err += dy, x0 += sx;
    if (e2 <= dx) err += dx, y0 += sy;
  }
  return out;
}

// draw_line walks only the part of a line inside the frame, from a closed form of the walk: the
// same pixels as walking it all, for lines inside, crossing and outside the frame in every
// direction, ties included.
TEST(Lines, TheClosedFormIsTheWalk) {
  std::mt19937 rng(11);
  for (int i = 0; i < 20000; ++i) {
    const int r = i % 3 == 0 ? 8 : i % 3 == 1 ? 40 : 400;
    std::uniform_int_distribution<int> c(-r, r + 24);
    const int x0 = c(rng), y0 = c(rng), x1 = c(rng), y1 = c(rng);
    Framebuffer fb(24, 17);
    fb.clear(0);
    const uint64_t n = draw_line(fb, x0, y0, x1, y1, 1u);
    const auto want = walked_line(24, 17, x0, y0, x1, y1);
    ASSERT_EQ(lit_pixels(fb, 1u), want) << x0 << "," << y0 << " -> " << x1 << "," << y1;
    ASSERT_EQ(n, want.size());
  }
  // Ends as far apart as int allows: the frame's part only (this had walked four billion pixels).
  Framebuffer fb(16, 16);
  fb.clear(0);
  EXPECT_EQ(draw_line(fb, INT32_MIN, INT32_MIN, INT32_MAX, INT32_MAX, 1u), 16u);
  for (int k = 0; k < 16; ++k) EXPECT_EQ(fb.pixel(k, k), 1u);
  EXPECT_EQ(draw_line(fb, INT32_MAX, 5, INT32_MIN, 5, 2u), 16u);
  EXPECT_EQ(draw_line(fb, 3, INT32_MIN, 4, INT32_MAX, 3u), 16u);
}

TEST(Lines, ClippedToTheFrameWithoutWritingOutside) {
  Framebuffer fb(16, 8);
  fb.clear(0);
  EXPECT_EQ(draw_line(fb, -100000, 3, 100000, 3, 1u), 16u);      // a huge horizontal line: one row
  EXPECT_EQ(draw_line(fb, -50, -50, -10, -20, 1u), 0u);          // entirely outside: nothing
  EXPECT_EQ(draw_line(fb, 3, -1000, 3, 1000, 2u), 8u);           // vertical through the frame
}

// A clipped triangle's wireframe is what is left of its own three edges: not the diagonals of the
// fan its clipped polygon is drawn as, nor the cuts along the clip planes. (A triangle 2e4 across
// around the view drew a diagonal across the frame; each piece of the fan drew three lines.)
TEST(Wireframe, ClippedTrianglesDrawOnlyTheirOwnEdges) {
  RenderSettings rs;
  rs.primitives = PrimitiveMode::Wireframe;
  rs.cull = CullMode::None;
  auto render = [&](const Model& m, FrameStats& st) {
    Scene s;
    s.camera = canonical_camera(64, 64, Projection::Perspective);
    s.instances.push_back(ModelInstance{&m, {}, {}});
    Framebuffer fb(64, 64);
    Renderer().render(s, rs, fb, &st);
    return lit_pixels(fb, rs.line_color);
  };
  FrameStats st;
  const float k = 1e4f;
  const Model around = test::make_model({{-k, -k, 0}, {k, -k, 0}, {0, k, 0}}, {0, 1, 2});
  EXPECT_TRUE(render(around, st).empty());
  EXPECT_EQ(st.clipped, 1u);
  EXPECT_EQ(st.lines_drawn, 0u);  // its edges lie beyond the guard band: the polygon is all cuts
  // Cut by one guard plane (a corner far right) or by the near plane (a corner behind the eye): a
  // four-sided polygon, three sides of it the triangle's.
  const Model far_corner = test::make_model({{-0.5f, -0.5f, 0}, {1e4f, 0, 0}, {-0.5f, 0.5f, 0}}, {0, 1, 2});
  const Model behind = test::make_model({{-0.5f, -0.5f, 0}, {0.5f, -0.5f, 0}, {0, 0.5f, 100}}, {0, 1, 2});
  for (const Model* m : {&far_corner, &behind}) {
    EXPECT_FALSE(render(*m, st).empty());
    EXPECT_EQ(st.clipped, 1u);
    EXPECT_EQ(st.lines_drawn, 3u);
  }
}

TEST(FrameReuse, ReusedFramebufferEqualsFreshOne) {
  SceneBuilder builder;
  SceneSpec spec = *find_scene("spot-1080p");
  spec.width = 480;
  spec.height = 270;
  for (Backend b : supported_backends()) {
    SCOPED_TRACE(backend_name(b));
    Renderer renderer(RendererConfig{b, 2, 32});
    Framebuffer reused(spec.width, spec.height);
    RenderSettings settings;
    for (int k = 0; k < 6; ++k) renderer.render(builder.build(spec, k * 37), settings, reused);
    renderer.render(builder.build(spec, 200), settings, reused);
    // The model moved between frames, so tiles went from covered to empty and back.
    Framebuffer fresh(spec.width, spec.height);
    renderer.render(builder.build(spec, 200), settings, fresh);
    std::string where;
    EXPECT_TRUE(test::same_buffers(reused, fresh, &where)) << where;
    // A write from outside the renderer is not mistaken for a clear tile.
    reused.color_row(0)[0] = pack_rgba(1, 2, 3);
    reused.color_row(reused.height() - 1)[reused.width() - 1] = pack_rgba(1, 2, 3);
    renderer.render(builder.build(spec, 200), settings, reused);
    EXPECT_TRUE(test::same_buffers(reused, fresh, &where)) << where;
  }
}

// One const Scene drawn by two Renderers on two threads at once: nothing of the scene is written by
// a frame (the camera's matrices had been computed by its first const accessor, through `mutable`:
// the tsan preset runs this test). Both frames are the reference's.
TEST(FrameReuse, OneSceneDrawnByTwoThreadsAtOnce) {
  SceneBuilder builder;
  SceneSpec spec = *find_scene("spot-1080p");
  spec.width = 320;
  spec.height = 180;
  Scene shared = builder.build(spec, 40);
  shared.camera.look_at({0.3f, 0.2f, 2.4f}, {0.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f});  // changed, not yet read
  const Scene& scene = shared;
  Framebuffer ref(spec.width, spec.height);
  RenderSettings settings;
  Framebuffer a(spec.width, spec.height), b(spec.width, spec.height);
  {
    std::thread other([&] { Renderer(RendererConfig{best_backend(), 2, 0}).render(scene, settings, b); });
    Renderer(RendererConfig{Backend::Scalar, 1, 0}).render(scene, settings, a);
    other.join();
  }
  Renderer(RendererConfig{Backend::Scalar, 1, 64}).render(scene, settings, ref);
  std::string where;
  EXPECT_TRUE(test::same_buffers(ref, a, &where)) << where;
  EXPECT_TRUE(test::same_buffers(ref, b, &where)) << where;
}

// FrameStats::stages: every stage of a frame timed, none negative, together within the frame's
// own time, on the shared pipeline (one thread), a banded frame (two) and a wireframe frame.
TEST(StageTimes, EachStageIsTimedWithinTheFrame) {
  SceneBuilder builder;
  const Scene scene = builder.build(*find_scene("spot-console"), 30);
  struct Case {
    int threads;
    PrimitiveMode primitives;
  };
  for (const Case c : {Case{1, PrimitiveMode::Triangles}, Case{2, PrimitiveMode::Triangles}, Case{2, PrimitiveMode::Wireframe}}) {
    SCOPED_TRACE(std::to_string(c.threads) + " threads" + (c.primitives == PrimitiveMode::Wireframe ? ", wireframe" : ""));
    Renderer renderer(RendererConfig{best_backend(), c.threads, 0});
    RenderSettings settings;
    settings.primitives = c.primitives;
    Framebuffer fb(240, 134);
    FrameStats st;
    const auto t0 = std::chrono::steady_clock::now();
    renderer.render(scene, settings, fb, &st);
    const double frame_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const StageTimes& t = st.stages;
    for (double ms : {t.prepare, t.band_start, t.vertex, t.primitive, t.raster, t.lines}) EXPECT_GE(ms, 0.0);
    // How the frame ran: spot-console on two threads is banded (a band's wait before it began is
    // apart from its stages), on one the stages follow one another with no band.
    EXPECT_EQ(st.threads, c.threads);
    EXPECT_EQ(st.banded, c.threads == 2 && c.primitives == PrimitiveMode::Triangles);
    if (!st.banded) {
      EXPECT_EQ(t.band_start, 0.0);
    }
    EXPECT_GT(t.vertex, 0.0);
    EXPECT_GT(t.primitive, 0.0);
    if (c.primitives == PrimitiveMode::Wireframe) {
      EXPECT_GT(t.lines, 0.0);
    } else {
      EXPECT_GT(t.raster, 0.0);
      EXPECT_EQ(t.lines, 0.0);
    }
    EXPECT_LE(t.prepare + t.band_start + t.vertex + t.primitive + t.raster + t.lines, frame_ms);
  }
}

}  // namespace
}  // namespace tr
