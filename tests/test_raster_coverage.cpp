// Coverage of the scalar reference: the fill rule on hand-computed cases, the scanline walk against
// the brute-force edge-function definition, watertightness of shared edges, and invariances.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "pipeline/edge_function.h"
#include "pipeline/edge_walk.h"
#include "test_util.h"

namespace tr {
namespace {

using test::px;
using test::TestTri;

int count_nonzero(const std::vector<uint32_t>& m) {
  return static_cast<int>(std::count_if(m.begin(), m.end(), [](uint32_t v) { return v != 0; }));
}

int covered_pixels(int w, int h, const std::vector<TestTri>& tris) {
  Framebuffer fb(w, h);
  test::raster_triangles(fb, tris);
  return count_nonzero(test::overdraw_map(fb));
}

// ---------------------------------------------------------------------------------------------
// Fill rule, hand-computed

// The fill-rule, watertightness, full-path and invariance tests run on every backend.
using FillRule = test::BackendParamTest;
using Watertight = test::BackendParamTest;
using Invariance = test::BackendParamTest;
using FullRasterPath = test::BackendParamTest;
INSTANTIATE_TEST_SUITE_P(Backends, FillRule, TILERAST_ALL_BACKENDS, test::backend_param_name);
INSTANTIATE_TEST_SUITE_P(Backends, Watertight, TILERAST_ALL_BACKENDS, test::backend_param_name);
INSTANTIATE_TEST_SUITE_P(Backends, Invariance, TILERAST_ALL_BACKENDS, test::backend_param_name);
INSTANTIATE_TEST_SUITE_P(Backends, FullRasterPath, TILERAST_ALL_BACKENDS, test::backend_param_name);

TEST_P(FillRule, D3DExamplePairSplitsTheDiagonal) {
  // Both triangles share the diagonal through 5 pixel centres. It is a left edge of the first
  // (interior at larger x), a right edge of the second: 10 + 5 and 10 + 0.
  const TestTri a(px(0), px(0), px(5), px(0), px(5), px(5));
  const TestTri b(px(0), px(5), px(0), px(0), px(5), px(5));
  Framebuffer fb(8, 8);
  test::raster_triangles(fb, {a});
  const auto ma = test::overdraw_map(fb);
  test::raster_triangles(fb, {b});
  const auto mb = test::overdraw_map(fb);
  EXPECT_EQ(count_nonzero(ma), 15);
  EXPECT_EQ(count_nonzero(mb), 10);
  for (std::size_t i = 0; i < ma.size(); ++i) EXPECT_FALSE(ma[i] && mb[i]) << "overlap at pixel " << i;
  // The diagonal centres (i, i) belong to the first triangle.
  for (int i = 0; i < 5; ++i) EXPECT_EQ(ma[static_cast<std::size_t>(i) * 8 + i], 1u) << i;
  // Either winding gives the same pixels.
  EXPECT_EQ(covered_pixels(8, 8, {a.reversed()}), 15);
  EXPECT_EQ(covered_pixels(8, 8, {b.reversed()}), 10);
}

TEST_P(FillRule, RectangleOfTwoTrianglesIs25PixelsOnce) {
  for (int diag = 0; diag < 2; ++diag) {
    const int32_t x0 = px(2), y0 = px(3), x1 = px(7), y1 = px(8);
    std::vector<TestTri> tris;
    if (diag == 0) {
      tris = {TestTri(x0, y0, x1, y0, x1, y1), TestTri(x0, y0, x1, y1, x0, y1)};
    } else {
      tris = {TestTri(x0, y0, x1, y0, x0, y1), TestTri(x1, y0, x1, y1, x0, y1)};
    }
    Framebuffer fb(12, 12);
    test::raster_triangles(fb, tris);
    for (int y = 0; y < 12; ++y)
      for (int x = 0; x < 12; ++x) {
        const bool inside = x >= 2 && x < 7 && y >= 3 && y < 8;
        EXPECT_EQ(fb.overdraw(x, y), inside ? 1u : 0u) << "diag " << diag << " pixel " << x << "," << y;
      }
  }
}

TEST_P(FillRule, VerticalEdgesThroughCentres) {
  // x in [2.5, 6.5]: column 2 (centre on the left edge) in, column 6 (on the right edge) out.
  const int32_t x0 = px(2.5), x1 = px(6.5), y0 = px(1), y1 = px(5);
  Framebuffer fb(10, 8);
  test::raster_triangles(fb, {TestTri(x0, y0, x1, y0, x1, y1), TestTri(x0, y0, x1, y1, x0, y1)});
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 10; ++x)
      EXPECT_EQ(fb.overdraw(x, y), (x >= 2 && x < 6 && y >= 1 && y < 5) ? 1u : 0u) << x << "," << y;
}

TEST_P(FillRule, HorizontalEdgesThroughCentres) {
  // y in [1.5, 4.5]: row 1 (centre on the top edge) in, row 4 (on the bottom edge) out.
  const int32_t x0 = px(1), x1 = px(5), y0 = px(1.5), y1 = px(4.5);
  Framebuffer fb(8, 8);
  test::raster_triangles(fb, {TestTri(x0, y0, x1, y0, x1, y1), TestTri(x0, y0, x1, y1, x0, y1)});
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x)
      EXPECT_EQ(fb.overdraw(x, y), (x >= 1 && x < 5 && y >= 1 && y < 4) ? 1u : 0u) << x << "," << y;
}

TEST_P(FillRule, SinglePixelTriangleAroundOneCentre) {
  const TestTri t(px(3.1), px(3.1), px(3.9), px(3.1), px(3.5), px(3.9));
  Framebuffer fb(8, 8);
  test::raster_triangles(fb, {t});
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) EXPECT_EQ(fb.overdraw(x, y), (x == 3 && y == 3) ? 1u : 0u) << x << "," << y;
  // A triangle between centres covers nothing: setup says so and nothing is written.
  const auto run = test::raster_triangles(fb, {TestTri(px(3.6), px(3.6), px(3.9), px(3.6), px(3.9), px(3.9))});
  EXPECT_EQ(run.results[0], SetupResult::Empty);
  EXPECT_EQ(count_nonzero(test::overdraw_map(fb)), 0);
}

TEST_P(FillRule, SliversOnTopAndBottomEdges) {
  const int32_t e = 1;  // 1/256 pixel
  // Flat top edge along the centres of row 10: the 40 centres on it are in.
  const TestTri top(px(0), px(10.5), px(40), px(10.5), px(40), px(10.5) + e);
  // Flat bottom edge along the same centres: out.
  const TestTri bottom(px(0), px(10.5), px(40), px(10.5) - e, px(40), px(10.5));
  EXPECT_EQ(covered_pixels(48, 16, {top}), 40);
  EXPECT_EQ(covered_pixels(48, 16, {top.reversed()}), 40);
  EXPECT_EQ(covered_pixels(48, 16, {bottom}), 0);
  EXPECT_EQ(covered_pixels(48, 16, {bottom.reversed()}), 0);
  // Together they form a thin quad: each centre exactly once.
  Framebuffer fb(48, 16);
  test::raster_triangles(fb, {top, TestTri(px(0), px(10.5), px(40), px(10.5) + e, px(0), px(10.5) + e)});
  EXPECT_EQ(count_nonzero(test::overdraw_map(fb)), 40);
  // A vertical sliver on the centres of column 7 (a left edge): 20 pixels; on its right side: 0.
  EXPECT_EQ(covered_pixels(16, 32, {TestTri(px(7.5), px(2), px(7.5) + e, px(22), px(7.5), px(22))}), 20);
  EXPECT_EQ(covered_pixels(16, 32, {TestTri(px(7.5), px(2), px(7.5), px(22), px(7.5) - e, px(22))}), 0);
  // Slivers that pass between centres cover nothing.
  EXPECT_EQ(covered_pixels(48, 16, {TestTri(px(0), px(10.6), px(40), px(10.6), px(40), px(10.9))}), 0);
}

TEST_P(FillRule, VertexExactlyOnACentre) {
  // Right triangle with its corner on centre (2.5, 2.5): top and left edges in, hypotenuse out.
  const TestTri a(px(2.5), px(2.5), px(6.5), px(2.5), px(2.5), px(6.5));
  // Its complement in the square [2.5, 6.5]^2: the hypotenuse is now its left edge.
  const TestTri b(px(6.5), px(6.5), px(2.5), px(6.5), px(6.5), px(2.5));
  EXPECT_EQ(covered_pixels(10, 10, {a}), 10);
  EXPECT_EQ(covered_pixels(10, 10, {b}), 6);
  Framebuffer fb(10, 10);
  test::raster_triangles(fb, {a, b});
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 10; ++x)
      EXPECT_EQ(fb.overdraw(x, y), (x >= 2 && x < 6 && y >= 2 && y < 6) ? 1u : 0u) << x << "," << y;
}

// ---------------------------------------------------------------------------------------------
// Scanline walk == edge-function definition

// A random triangle: vertices on the 1/256 grid (or on the half-pixel grid, so that edges and
// vertices hit centres), size 2^0..2^10 px, around a centre that may be off-screen (negative too),
// with shared y coordinates now and then (flat tops and bottoms).
struct RandomTriangles {
  std::mt19937 rng;
  explicit RandomTriangles(uint32_t seed) : rng(seed) {}

  int32_t uniform(int32_t lo, int32_t hi) { return std::uniform_int_distribution<int32_t>(lo, hi)(rng); }

  TestTri next(int frame_w, int frame_h, int max_log2 = 10) {
    const int lg = uniform(0, max_log2);
    const int32_t size = (1 << lg) * kSubpixelOne;
    const int32_t cx = uniform(-size / 2 - 64 * 256, frame_w * 256 + size / 2);
    const int32_t cy = uniform(-size / 2 - 64 * 256, frame_h * 256 + size / 2);
    const bool half_grid = uniform(0, 3) == 0;
    TestTri t;
    for (int i = 0; i < 3; ++i) {
      int32_t x = cx + uniform(-size / 2, size / 2), y = cy + uniform(-size / 2, size / 2);
      if (half_grid) {
        x = static_cast<int32_t>(floor_div(x, 128) * 128);
        y = static_cast<int32_t>(floor_div(y, 128) * 128);
      }
      t.x[i] = x;
      t.y[i] = y;
    }
    const int shape = uniform(0, 9);
    if (shape == 0) t.y[1] = t.y[0];  // flat edge v0-v1
    if (shape == 1) t.y[2] = t.y[1];
    if (shape == 2) t.x[1] = t.x[0];  // vertical edge
    return t;
  }
};

// The canonical ScreenTriangle setup would make (v0 = minimum (y, x), winding kept), unclamped.
ScreenTriangle canonical(const TestTri& t) {
  int first = 0;
  for (int i = 1; i < 3; ++i)
    if (t.y[i] < t.y[first] || (t.y[i] == t.y[first] && t.x[i] < t.x[first])) first = i;
  ScreenTriangle s{};
  for (int i = 0; i < 3; ++i) {
    s.x[i] = t.x[(first + i) % 3];
    s.y[i] = t.y[(first + i) % 3];
  }
  return s;
}

// Checks the walk's span on every row of the triangle against the edge functions. Small
// triangles: every pixel of the bounding box (and a ring around it). Large ones: the covered set
// of a row is an interval (intersection of three half-lines), so [b, e) is proven exact by b and
// e - 1 covered and b - 1 and e not; an empty span is checked pixel by pixel along the row.
// Returns the number of failures (reporting the first few).
int check_walk(const TestTri& in, bool full_bbox, std::mt19937& rng) {
  const ScreenTriangle t = canonical(in);
  const EdgeFunctions e = make_edge_functions(t.x, t.y);
  const int32_t min_x = std::min({t.x[0], t.x[1], t.x[2]}), max_x = std::max({t.x[0], t.x[1], t.x[2]});
  const int32_t bx0 = first_centre_at_or_after(min_x), bx1 = first_centre_at_or_after(max_x);
  const int32_t row0 = triangle_first_row(t), row1 = first_centre_at_or_after(std::max(t.y[1], t.y[2]));
  int failures = 0;
  auto fail = [&](const std::string& what) {
    if (++failures <= 3) ADD_FAILURE() << what;
  };
  std::vector<std::pair<int32_t, int32_t>> spans;
  ScanlineWalk w = row0 < row1 ? scanline_walk_start(t, row0) : ScanlineWalk{};
  for (int32_t y = row0; y < row1; ++y) {
    int32_t b, en;
    scanline_walk_span(w, b, en);
    scanline_walk_next(w, t);
    spans.emplace_back(b, en);
    if (full_bbox) {
      for (int32_t x = bx0 - 1; x <= bx1; ++x) {
        const bool walk = x >= b && x < en;
        if (walk != e.covers_pixel(x, y))
          fail("pixel " + std::to_string(x) + "," + std::to_string(y) + ": walk " + std::to_string(walk));
      }
    } else if (b < en) {
      if (!e.covers_pixel(b, y) || !e.covers_pixel(en - 1, y) || e.covers_pixel(b - 1, y) || e.covers_pixel(en, y))
        fail("row " + std::to_string(y) + " span [" + std::to_string(b) + "," + std::to_string(en) + ") not exact");
    } else {
      for (int32_t x = bx0; x < bx1; ++x)
        if (e.covers_pixel(x, y)) {
          fail("row " + std::to_string(y) + ": empty span but pixel " + std::to_string(x) + " covered");
          break;
        }
    }
  }
  // Nothing outside the row range (one row above and below, every column of the box).
  for (int32_t y : {row0 - 1, row1})
    for (int32_t x = bx0 - 1; x <= bx1; ++x)
      if (e.covers_pixel(x, y)) fail("pixel outside the row range covered: " + std::to_string(x) + "," + std::to_string(y));
  // Starting the walk on any row (as a tile below the top does) gives the same spans.
  if (row1 - row0 > 1) {
    const int32_t start = std::uniform_int_distribution<int32_t>(row0 + 1, row1 - 1)(rng);
    ScanlineWalk w2 = scanline_walk_start(t, start);
    for (int32_t y = start; y < row1; ++y) {
      int32_t b, en;
      scanline_walk_span(w2, b, en);
      scanline_walk_next(w2, t);
      const auto& s = spans[static_cast<std::size_t>(y - row0)];
      const bool same = (b == s.first && en == s.second) || (b >= en && s.first >= s.second);
      if (!same) {
        fail("walk started at row " + std::to_string(start) + " differs at row " + std::to_string(y));
        break;
      }
    }
  }
  return failures;
}

// The SIMD backends take a span end ceil(N / D) from a double division (simd/kernel.inl,
// row_spans), exact while |N| < 2^50, 0 < D < 2^31 and |N / D| < 2^15: here with N and D at those
// limits and N a whole multiple of D or one off it, where a rounding error would show first.
TEST(SpanDivision, DoubleQuotientHasTheExactCeiling) {
  std::mt19937_64 rng(5);
  auto uniform = [&](int64_t lo, int64_t hi) { return std::uniform_int_distribution<int64_t>(lo, hi)(rng); };
  auto exact_ceil = [](int64_t n, int64_t d) { return -floor_div(-n, d); };
  int failures = 0;
  for (int i = 0; i < 1000000 && failures < 3; ++i) {
    const int64_t d = i % 4 == 0 ? (int64_t{1} << 31) - uniform(1, 1000) : uniform(1, (int64_t{1} << 31) - 1);
    const int64_t max_q = std::min<int64_t>((int64_t{1} << 15) - 1, ((int64_t{1} << 50) - 1) / d - 1);
    const int64_t k = i % 3 == 0 ? (uniform(0, 1) ? max_q : -max_q) : uniform(-max_q, max_q);
    const int64_t n = k * d + (i % 5 == 0 ? uniform(-d + 1, d - 1) : uniform(-1, 1));
    const double q = std::ceil(static_cast<double>(n) / static_cast<double>(d));
    if (static_cast<int64_t>(q) != exact_ceil(n, d) && ++failures <= 3)
      ADD_FAILURE() << "ceil(" << n << " / " << d << "): " << q << ", exactly " << exact_ceil(n, d);
  }
  EXPECT_EQ(failures, 0);
}

TEST(ScanlineVsEdgeFunctions, HundredThousandRandomTriangles) {
  const uint32_t seed = 20240611u;
  SCOPED_TRACE("seed " + std::to_string(seed));
  RandomTriangles gen(seed);
  std::mt19937 rng(seed ^ 0x9e3779b9u);
  int tested = 0, failed = 0;
  for (int i = 0; i < 100000 && failed < 5; ++i) {
    TestTri t = gen.next(1024, 1024);
    if (gen.uniform(0, 1)) t = t.reversed();
    if (signed_area2(t.x, t.y) == 0) continue;
    const int64_t bw = (std::max({t.x[0], t.x[1], t.x[2]}) - std::min({t.x[0], t.x[1], t.x[2]})) / 256 + 2;
    const int64_t bh = (std::max({t.y[0], t.y[1], t.y[2]}) - std::min({t.y[0], t.y[1], t.y[2]})) / 256 + 2;
    const bool full = bw * bh <= 64 * 64 || i % 500 == 0;
    const int f = check_walk(t, full, rng);
    ++tested;
    if (f) {
      ++failed;
      ADD_FAILURE() << "triangle " << i << ": (" << t.x[0] << "," << t.y[0] << ") (" << t.x[1] << "," << t.y[1]
                    << ") (" << t.x[2] << "," << t.y[2] << ") [fixed point]";
    }
  }
  EXPECT_GT(tested, 95000);
}

// The test backend's coverage of tris in a w x h frame with tiles of `tile` (its overdraw counts and
// its count of covered pixels) against the edge-function definition; reports the first difference.
bool matches_brute_force(int w, int h, const std::vector<TestTri>& tris, int tile, int batch) {
  Framebuffer fb(w, h);
  test::RasterOptions o;
  o.tile_size = tile;
  const auto run = test::raster_triangles(fb, tris, o);
  const auto got = test::overdraw_map(fb);
  const auto want = test::brute_force_counts(w, h, tris);
  uint64_t sum = 0;
  for (uint32_t v : want) sum += v;
  EXPECT_EQ(run.counters.pixels_covered, sum) << "batch " << batch;
  for (std::size_t p = 0; p < got.size(); ++p)
    if (got[p] != want[p]) {
      ADD_FAILURE() << "batch " << batch << " tile " << tile << ": pixel " << p % w << "," << p / w << " raster "
                    << got[p] << " brute force " << want[p];
      return false;
    }
  return true;
}

TEST_P(FullRasterPath, MatchesBruteForce) {
  const uint32_t seed = 7u;
  SCOPED_TRACE("seed " + std::to_string(seed));
  RandomTriangles gen(seed);
  constexpr int W = 160, H = 120;
  const int tiles[] = {16, 32, 64, 128};
  int batches_failed = 0;
  for (int batch = 0; batch < 300 && batches_failed < 3; ++batch) {
    std::vector<TestTri> tris;
    for (int i = 0; i < 10; ++i) {
      TestTri t = gen.next(W, H, 8);
      if (gen.uniform(0, 1)) t = t.reversed();
      tris.push_back(t);
    }
    if (!matches_brute_force(W, H, tris, tiles[batch % 4], batch)) ++batches_failed;
  }
}

// Triangles that reach out to the guard band (vertices up to 16,383 pixels outside the frame, where
// the span ends' numerators are largest), slivers a sub-pixel high or wide over all of it, and
// edges nearly horizontal or vertical: the SIMD backends take each row's span from a double
// division (simd/kernel.inl, row_spans), exact only within those bounds.
TEST_P(FullRasterPath, FarVerticesMatchBruteForce) {
  const uint32_t seed = 11u;
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  auto uniform = [&](int32_t lo, int32_t hi) { return std::uniform_int_distribution<int32_t>(lo, hi)(rng); };
  constexpr int W = 192, H = 144;
  const int32_t far = static_cast<int32_t>(kGuardBandPixels - 1) * kSubpixelOne;
  const int32_t x_lo = -far, x_hi = W * kSubpixelOne + far, y_lo = -far, y_hi = H * kSubpixelOne + far;
  auto inside = [&](int32_t& x, int32_t& y) {
    x = uniform(0, W * kSubpixelOne);
    y = uniform(0, H * kSubpixelOne);
  };
  const int tiles[] = {16, 32, 64, 128};
  int batches_failed = 0;
  for (int batch = 0; batch < 120 && batches_failed < 3; ++batch) {
    std::vector<TestTri> tris;
    for (int i = 0; i < 8; ++i) {
      TestTri t;
      for (int v = 0; v < 3; ++v) {
        t.x[v] = uniform(x_lo, x_hi);
        t.y[v] = uniform(y_lo, y_hi);
      }
      switch (uniform(0, 4)) {
        case 0: inside(t.x[0], t.y[0]); break;  // one vertex in the frame, two far out
        case 1:  // a sliver across the frame, its long edges 1 to 3 sub-pixels from horizontal
          t.x[0] = x_lo + uniform(0, 255);
          t.x[1] = x_hi - uniform(0, 255);
          t.y[0] = uniform(0, H * kSubpixelOne);
          t.y[1] = t.y[0] + uniform(-3, 3);
          inside(t.x[2], t.y[2]);
          break;
        case 2:  // the same, from vertical
          t.y[0] = y_lo + uniform(0, 255);
          t.y[1] = y_hi - uniform(0, 255);
          t.x[0] = uniform(0, W * kSubpixelOne);
          t.x[1] = t.x[0] + uniform(-3, 3);
          inside(t.x[2], t.y[2]);
          break;
        case 3:  // a thin wedge from far out, its tip in the frame
          inside(t.x[0], t.y[0]);
          t.x[2] = t.x[1] + uniform(-512, 512);
          t.y[2] = t.y[1] + uniform(-512, 512);
          break;
        default: break;  // all three far out: most miss the frame, some cover all of it
      }
      // Half of them with every vertex on a pixel centre, so that the edges pass through centres
      // (a span end that is a whole quotient, where an inexact division would err first).
      if (uniform(0, 1))
        for (int v = 0; v < 3; ++v) {
          t.x[v] = static_cast<int32_t>(floor_div(t.x[v], kSubpixelOne) * kSubpixelOne + kSubpixelHalf);
          t.y[v] = static_cast<int32_t>(floor_div(t.y[v], kSubpixelOne) * kSubpixelOne + kSubpixelHalf);
        }
      if (uniform(0, 1)) t = t.reversed();
      tris.push_back(t);
    }
    if (!matches_brute_force(W, H, tris, tiles[batch % 4], batch)) ++batches_failed;
  }
}

// ---------------------------------------------------------------------------------------------
// Watertightness

// Every pixel whose centre is strictly inside the union polygon is covered exactly once, every one
// strictly outside never, and none more than once (boundary centres: 0 or 1 by the fill rule).
void expect_watertight(const Framebuffer& fb, const std::vector<glm::i64vec2>& boundary, const std::string& what) {
  int bad = 0, inside = 0;
  for (int y = 0; y < fb.height(); ++y)
    for (int x = 0; x < fb.width(); ++x) {
      bool on_edge;
      const int wn = test::winding_number(boundary, pixel_centre_fixed(x), pixel_centre_fixed(y), on_edge);
      const uint32_t n = fb.overdraw(x, y);
      const bool ok = on_edge ? n <= 1 : n == (wn != 0 ? 1u : 0u);
      inside += !on_edge && wn != 0;
      if (!ok && ++bad <= 3)
        ADD_FAILURE() << what << ": pixel " << x << "," << y << " count " << n << (on_edge ? " (on boundary)" : wn ? " inside" : " outside");
    }
  EXPECT_EQ(bad, 0) << what;
  EXPECT_GT(inside, 0) << what;
}

TEST_P(Watertight, Fans) {
  const uint32_t seed = 99u;
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  constexpr int W = 128, H = 128;
  for (int n = 3; n <= 64; ++n) {
    // Sorted angles with every gap below pi, so each triangle is proper and the rim is star-shaped.
    std::vector<double> ang;
    for (;;) {
      ang.clear();
      for (int i = 0; i < n; ++i) ang.push_back(uni(0.0, 2.0 * M_PI));
      std::sort(ang.begin(), ang.end());
      bool ok = true;
      for (int i = 0; i < n; ++i) {
        const double gap = i + 1 < n ? ang[i + 1] - ang[i] : ang[0] + 2.0 * M_PI - ang[i];
        ok &= gap < M_PI * 0.95 && gap > 1e-3;
      }
      if (ok) break;
    }
    // Centre on the 1/256 grid, or exactly on a pixel centre every third fan.
    int32_t cx = static_cast<int32_t>(uni(40, 88) * 256), cy = static_cast<int32_t>(uni(40, 88) * 256);
    if (n % 3 == 0) cx = cx / 256 * 256 + 128, cy = cy / 256 * 256 + 128;
    std::vector<glm::i64vec2> rim;
    for (int i = 0; i < n; ++i) {
      const double r = uni(10.0, 70.0) * 256;  // partly off-screen sometimes
      rim.emplace_back(cx + static_cast<int64_t>(std::lround(r * std::cos(ang[i]))),
                       cy + static_cast<int64_t>(std::lround(r * std::sin(ang[i]))));
    }
    std::vector<TestTri> tris;
    for (int i = 0; i < n; ++i) {
      const auto a = rim[i], b = rim[(i + 1) % n];
      TestTri t(cx, cy, static_cast<int32_t>(a.x), static_cast<int32_t>(a.y), static_cast<int32_t>(b.x), static_cast<int32_t>(b.y));
      if (rng() & 1) t = t.reversed();
      tris.push_back(t);
    }
    Framebuffer fb(W, H);
    test::RasterOptions o;
    o.tile_size = 16 << (n % 4);
    test::raster_triangles(fb, tris, o);
    expect_watertight(fb, rim, "fan of " + std::to_string(n));
    if (HasFailure()) break;
  }
}

TEST_P(Watertight, JitteredGrids) {
  const uint32_t seed = 4242u;
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  constexpr int W = 256, H = 192;
  for (int round = 0; round < 6; ++round) {
    const int cell = 3 + round * 3;  // pixels
    const int nx = (W + 2 * cell) / cell + 1, ny = (H + 2 * cell) / cell + 1;
    const int jitter = cell * 256 / 8;  // small enough that no cell folds over
    const bool half_grid = round % 2 == 1;  // vertices on half-pixel positions: edges through centres
    std::vector<glm::i64vec2> v;
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) {
        int64_t x = (i * cell - cell) * 256 + std::uniform_int_distribution<int>(-jitter, jitter)(rng);
        int64_t y = (j * cell - cell) * 256 + std::uniform_int_distribution<int>(-jitter, jitter)(rng);
        if (half_grid) x = floor_div(x, 128) * 128, y = floor_div(y, 128) * 128;
        v.emplace_back(x, y);
      }
    auto at = [&](int i, int j) { return v[static_cast<std::size_t>(j) * (nx + 1) + i]; };
    auto tri = [&](std::vector<TestTri>& out, glm::i64vec2 a, glm::i64vec2 b, glm::i64vec2 c) {
      TestTri t(int32_t(a.x), int32_t(a.y), int32_t(b.x), int32_t(b.y), int32_t(c.x), int32_t(c.y));
      if (rng() & 1) t = t.reversed();
      out.push_back(t);
    };
    // Two triangles per cell, with a random diagonal direction and random windings.
    auto cells = [&](int i0, int j0, int i1, int j1) {
      std::vector<TestTri> out;
      for (int j = j0; j < j1; ++j)
        for (int i = i0; i < i1; ++i) {
          if (rng() & 1) {
            tri(out, at(i, j), at(i + 1, j), at(i + 1, j + 1));
            tri(out, at(i, j), at(i + 1, j + 1), at(i, j + 1));
          } else {
            tri(out, at(i, j), at(i + 1, j), at(i, j + 1));
            tri(out, at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
          }
        }
      return out;
    };
    const std::vector<TestTri> tris = cells(0, 0, nx, ny);
    std::vector<glm::i64vec2> boundary;
    for (int i = 0; i <= nx; ++i) boundary.push_back(at(i, 0));
    for (int j = 1; j <= ny; ++j) boundary.push_back(at(nx, j));
    for (int i = nx - 1; i >= 0; --i) boundary.push_back(at(i, ny));
    for (int j = ny - 1; j > 0; --j) boundary.push_back(at(0, j));
    Framebuffer fb(W, H);
    test::RasterOptions o;
    o.tile_size = 16 << (round % 4);
    test::raster_triangles(fb, tris, o);
    // The grid extends past the frame on every side, so every pixel is inside: exactly once.
    expect_watertight(fb, boundary, "grid cell " + std::to_string(cell) + " (" + std::to_string(tris.size()) + " triangles)");
    // An inner sub-grid, entirely on screen, with its own boundary.
    const int i0 = 3, j0 = 3, i1 = nx - 4, j1 = ny - 4;
    const std::vector<TestTri> inner = cells(i0, j0, i1, j1);
    std::vector<glm::i64vec2> inner_boundary;
    for (int i = i0; i <= i1; ++i) inner_boundary.push_back(at(i, j0));
    for (int j = j0 + 1; j <= j1; ++j) inner_boundary.push_back(at(i1, j));
    for (int i = i1 - 1; i >= i0; --i) inner_boundary.push_back(at(i, j1));
    for (int j = j1 - 1; j > j0; --j) inner_boundary.push_back(at(i0, j));
    test::raster_triangles(fb, inner, o);
    expect_watertight(fb, inner_boundary, "inner grid cell " + std::to_string(cell));
    if (HasFailure()) break;
  }
}

// ---------------------------------------------------------------------------------------------
// Invariances

TEST_P(Invariance, WholePixelTranslationShiftsCoverage) {
  const uint32_t seed = 1234u;
  SCOPED_TRACE("seed " + std::to_string(seed));
  RandomTriangles gen(seed);
  constexpr int W = 96, H = 96;
  for (int round = 0; round < 40; ++round) {
    std::vector<TestTri> tris;
    for (int i = 0; i < 6; ++i) {
      TestTri t = gen.next(W, H, 6);
      // Keep it off the frame borders (so the shifted copy shows the same pixels).
      for (int k = 0; k < 3; ++k) {
        t.x[k] = std::clamp(t.x[k], 16 * 256, (W - 32) * 256);
        t.y[k] = std::clamp(t.y[k], 16 * 256, (H - 32) * 256);
      }
      tris.push_back(t);
    }
    const int dx = gen.uniform(-15, 15), dy = gen.uniform(-15, 15);
    std::vector<TestTri> moved = tris;
    for (TestTri& t : moved)
      for (int k = 0; k < 3; ++k) t.x[k] += dx * 256, t.y[k] += dy * 256;
    Framebuffer a(W, H), b(W, H);
    test::raster_triangles(a, tris);
    test::raster_triangles(b, moved);
    int bad = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const int sx = x - dx, sy = y - dy;
        const uint32_t want = (sx >= 0 && sx < W && sy >= 0 && sy < H) ? a.overdraw(sx, sy) : 0u;
        if (b.overdraw(x, y) != want && ++bad <= 3)
          ADD_FAILURE() << "round " << round << " shift " << dx << "," << dy << " pixel " << x << "," << y;
      }
    if (bad) break;
  }
}

// Random triangles with per-vertex 1/w and varyings, overlapping, drawn with a Gouraud state so
// that colour and depth depend on every attribute plane.
std::vector<TestTri> attributed_triangles(uint32_t seed, int n, int w, int h) {
  RandomTriangles gen(seed);
  std::uniform_real_distribution<float> u01(0.05f, 1.0f);
  std::vector<TestTri> tris;
  for (int i = 0; i < n; ++i) {
    TestTri t = gen.next(w, h, 8);
    for (int k = 0; k < 3; ++k) {
      t.inv_w[k] = u01(gen.rng);
      for (int c = 0; c < 3; ++c) t.var[k][c] = u01(gen.rng);
    }
    tris.push_back(t);
  }
  return tris;
}

TEST_P(Invariance, VertexRotationGivesIdenticalBytes) {
  const uint32_t seed = 555u;
  SCOPED_TRACE("seed " + std::to_string(seed));
  constexpr int W = 200, H = 150;
  const auto tris = attributed_triangles(seed, 300, W, H);
  test::RasterOptions o;
  o.gouraud = true;
  Framebuffer base(W, H);
  test::raster_triangles(base, tris, o);
  for (int rot = 1; rot <= 2; ++rot) {
    std::vector<TestTri> r;
    for (const TestTri& t : tris) r.push_back(t.rotated(rot));
    Framebuffer fb(W, H);
    test::raster_triangles(fb, r, o);
    std::string where;
    EXPECT_TRUE(test::same_buffers(base, fb, &where)) << "rotation " << rot << ": " << where;
  }
  // Sanity: the image really depends on the attributes (many distinct colours).
  std::vector<uint32_t> colors;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) colors.push_back(base.pixel(x, y));
  std::sort(colors.begin(), colors.end());
  EXPECT_GT(std::unique(colors.begin(), colors.end()) - colors.begin(), 1000);
}

TEST_P(Invariance, TileSizesGiveIdenticalBuffers) {
  const uint32_t seed = 31337u;
  SCOPED_TRACE("seed " + std::to_string(seed));
  constexpr int W = 333, H = 211;  // not a multiple of any tile size
  auto tris = attributed_triangles(seed, 400, W, H);
  // Plus a few that cover whole tiles (the full-tile fast path).
  TestTri big(px(-50), px(-40), px(W + 300), px(10), px(20), px(H + 200));
  big.inv_w[0] = 0.9f, big.inv_w[1] = 0.02f, big.inv_w[2] = 0.5f;
  tris.insert(tris.begin(), big);
  test::RasterOptions o;
  o.gouraud = true;
  o.tile_size = 16;
  Framebuffer ref(W, H);
  const auto ref_run = test::raster_triangles(ref, tris, o);
  EXPECT_GT(ref_run.bins.full_tiles, 0u);
  for (int tile : {32, 64, 128}) {
    o.tile_size = tile;
    Framebuffer fb(W, H);
    const auto run = test::raster_triangles(fb, tris, o);
    std::string where;
    EXPECT_TRUE(test::same_buffers(ref, fb, &where)) << "tile " << tile << ": " << where;
    EXPECT_EQ(run.counters.pixels_covered, ref_run.counters.pixels_covered) << tile;
    EXPECT_EQ(run.counters.pixels_shaded, ref_run.counters.pixels_shaded) << tile;
  }
}

}  // namespace
}  // namespace tr
