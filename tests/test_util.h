#pragma once
// Shared helpers for the raster and pipeline suites: rasterize hand-made fixed-point screen
// triangles through the real setup -> binning -> raster_tile_scalar path, brute-force coverage from
// the edge-function definition, exact point-in-polygon, scene construction and image hashing.
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <gtest/gtest.h>

#include "backend.h"

#include "pipeline/draw_state.h"
#include "pipeline/edge_function.h"
#include "pipeline/fixed_point.h"
#include "pipeline/framebuffer.h"
#include "pipeline/raster.h"
#include "pipeline/setup.h"
#include "pipeline/tile_bins.h"
#include "pipeline/tile_scratch.h"
#include "scene/model.h"

namespace tr::test {

// Pixels to 24.8 fixed point.
inline constexpr int32_t px(double p) { return static_cast<int32_t>(p * kSubpixelOne); }

// One triangle in snapped screen space. inv_w gives 1/w (and the depth) per vertex; var the three
// varyings a Gouraud draw interpolates as its lighting factor (so colour follows the attributes).
struct TestTri {
  int32_t x[3], y[3];
  float inv_w[3] = {1.0f, 1.0f, 1.0f};
  float var[3][3] = {{1.0f, 1.0f, 1.0f}, {1.0f, 1.0f, 1.0f}, {1.0f, 1.0f, 1.0f}};
  uint16_t draw = 0;

  TestTri() = default;
  TestTri(int32_t x0, int32_t y0, int32_t x1, int32_t y1, int32_t x2, int32_t y2) : x{x0, x1, x2}, y{y0, y1, y2} {}

  // The same triangle with the vertex order reversed (the other winding).
  TestTri reversed() const {
    TestTri t = *this;
    for (int i = 0; i < 3; ++i) {
      t.x[i] = x[2 - i];
      t.y[i] = y[2 - i];
      t.inv_w[i] = inv_w[2 - i];
      for (int k = 0; k < 3; ++k) t.var[i][k] = var[2 - i][k];
    }
    return t;
  }
  // (v0, v1, v2) -> (v1, v2, v0), n times.
  TestTri rotated(int n = 1) const {
    TestTri t = *this;
    for (int i = 0; i < 3; ++i) {
      const int j = (i + n) % 3;
      t.x[i] = x[j];
      t.y[i] = y[j];
      t.inv_w[i] = inv_w[j];
      for (int k = 0; k < 3; ++k) t.var[i][k] = var[j][k];
    }
    return t;
  }
};

inline DrawState unlit_draw(uint32_t color = pack_rgba(255, 255, 255)) {
  DrawState ds;
  ds.mode = ShadingMode::Unlit;
  ds.perspective = true;
  ds.base_packed = color;
  ds.base[0] = ds.base[1] = ds.base[2] = 1.0f;
  return ds;
}

// Colour = the three interpolated (perspective-correct) varyings: exercises the attribute planes.
inline DrawState gouraud_draw() {
  DrawState ds;
  ds.mode = ShadingMode::Gouraud;
  ds.perspective = true;
  ds.base[0] = ds.base[1] = ds.base[2] = 1.0f;
  ds.light_plane = 0;
  ds.plane_count = 3;
  return ds;
}

struct RasterOptions {
  int tile_size = 64;
  CullMode cull = CullMode::None;
  bool gouraud = false;  // default draw: Gouraud on the varyings (else Unlit white)
  std::vector<DrawState> draws;  // overrides the default draw when not empty
  uint32_t clear_color = pack_rgba(0, 0, 0);
};

struct RasterRun {
  RasterCounters counters;
  std::vector<SetupResult> results;  // per input triangle
  BinStats bins;
};

// The raster backend raster_triangles() uses: tests parameterized over backends set it (see
// BackendParamTest below), everything else gets the scalar reference.
inline Backend& test_backend() {
  static Backend b = Backend::Scalar;
  return b;
}

// A test fixture run once per backend; unsupported ones are skipped with a message.
class BackendParamTest : public ::testing::TestWithParam<Backend> {
 protected:
  void SetUp() override {
    if (!backend_supported(GetParam())) GTEST_SKIP() << backend_name(GetParam()) << " is not supported by this CPU (" << cpu_isa_summary() << ")";
    test_backend() = GetParam();
  }
  void TearDown() override { test_backend() = Backend::Scalar; }
};
inline std::string backend_param_name(const ::testing::TestParamInfo<Backend>& info) { return backend_name(info.param); }
#define TILERAST_ALL_BACKENDS \
  ::testing::Values(::tr::Backend::Scalar, ::tr::Backend::Sse41, ::tr::Backend::Avx2, ::tr::Backend::Avx512)

// Setup, binning (one chunk) and the tile raster of test_backend(), with overdraw counting on.
inline RasterRun raster_triangles(Framebuffer& fb, const std::vector<TestTri>& tris, const RasterOptions& o = {}) {
  fb.enable_overdraw(true);
  const TileGrid grid(fb.width(), fb.height(), o.tile_size);
  std::vector<DrawState> draws = o.draws;
  if (draws.empty()) draws.push_back(o.gouraud ? gouraud_draw() : unlit_draw());
  const int nvar = draws[0].mode == ShadingMode::Gouraud ? 3 : 0;
  const uint32_t bytes = screen_triangle_bytes(nvar);
  ChunkBins bins;
  bins.reset(grid.count());
  RasterRun run;
  for (const TestTri& t : tris) {
    SetupInput in;
    for (int i = 0; i < 3; ++i) {
      in.v[i] = ProjectedVertex{t.x[i], t.y[i], t.inv_w[i], t.inv_w[i]};
      in.var[i] = t.var[i];
    }
    SetupParams sp;
    sp.viewport = {fb.width(), fb.height()};
    sp.cull = o.cull;
    sp.perspective = true;
    sp.varying_count = nvar;
    sp.draw = t.draw;
    ScreenTriangle* st = bins.reserve(bytes);
    const SetupResult r = setup_triangle(in, sp, st);
    run.results.push_back(r);
    if (r != SetupResult::Ok) continue;
    const uint32_t ref = bins.commit(bytes);
    bins.bin(*st, ref, grid, run.bins);
  }
  bins.finalize(grid.count());
  const RasterTarget target{fb.color_row(0), fb.depth_row(0), fb.overdraw_row(0), fb.stride()};
  TileScratch scratch;  // deferred shading, as the renderer's threads have it
  for (int tile = 0; tile < grid.count(); ++tile) {
    const BinRange range = bins.range(tile);
    TileWork work{target, grid.rect(tile), draws.data(), &range, range.count ? 1 : 0, o.clear_color, true};
    work.scratch = scratch.get();
    backend_raster_fn(test_backend())(work, run.counters);
  }
  return run;
}

// Overdraw counts as a dense width * height array.
inline std::vector<uint32_t> overdraw_map(const Framebuffer& fb) {
  std::vector<uint32_t> m(static_cast<std::size_t>(fb.width()) * fb.height());
  for (int y = 0; y < fb.height(); ++y)
    for (int x = 0; x < fb.width(); ++x) m[static_cast<std::size_t>(y) * fb.width() + x] = fb.overdraw(x, y);
  return m;
}

// Brute-force coverage counts from the edge-function definition (make_edge_functions), skipping
// zero-area triangles (which cover nothing).
inline std::vector<uint32_t> brute_force_counts(int w, int h, const std::vector<TestTri>& tris) {
  std::vector<uint32_t> m(static_cast<std::size_t>(w) * h, 0);
  for (const TestTri& t : tris) {
    if (signed_area2(t.x, t.y) == 0) continue;
    const EdgeFunctions e = make_edge_functions(t.x, t.y);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) m[static_cast<std::size_t>(y) * w + x] += e.covers_pixel(x, y) ? 1 : 0;
  }
  return m;
}

// Exact winding number of the fixed-point pixel centre (px, py) in a closed polygon; sets on_edge
// when the point lies on the boundary (then the winding number means nothing).
inline int winding_number(const std::vector<glm::i64vec2>& poly, int64_t px, int64_t py, bool& on_edge) {
  int wn = 0;
  on_edge = false;
  const std::size_t n = poly.size();
  for (std::size_t i = 0; i < n; ++i) {
    const glm::i64vec2 a = poly[i], b = poly[(i + 1) % n];
    const int64_t cross = (b.x - a.x) * (py - a.y) - (px - a.x) * (b.y - a.y);
    if (cross == 0 && px >= std::min(a.x, b.x) && px <= std::max(a.x, b.x) && py >= std::min(a.y, b.y) &&
        py <= std::max(a.y, b.y)) {
      on_edge = true;
      return 0;
    }
    if (a.y <= py) {
      if (b.y > py && cross > 0) ++wn;
    } else if (b.y <= py && cross < 0) {
      --wn;
    }
  }
  return wn;
}

// FNV-1a over the visible colour bytes, row by row (padding excluded).
inline uint64_t fnv1a_color(const Framebuffer& fb) {
  uint64_t h = 1469598103934665603ull;
  for (int y = 0; y < fb.height(); ++y) {
    const auto* bytes = reinterpret_cast<const unsigned char*>(fb.color_row(y));
    for (int i = 0; i < fb.width() * 4; ++i) {
      h ^= bytes[i];
      h *= 1099511628211ull;
    }
  }
  return h;
}

// Byte-for-byte comparison of colour and depth (and overdraw when both have it).
inline bool same_buffers(const Framebuffer& a, const Framebuffer& b, std::string* where = nullptr) {
  if (a.width() != b.width() || a.height() != b.height()) return false;
  for (int y = 0; y < a.height(); ++y) {
    for (int x = 0; x < a.width(); ++x) {
      const float da = a.depth(x, y), db = b.depth(x, y);
      const bool od = a.overdraw_enabled() && b.overdraw_enabled() && a.overdraw(x, y) != b.overdraw(x, y);
      if (a.pixel(x, y) != b.pixel(x, y) || std::memcmp(&da, &db, sizeof da) != 0 || od) {
        if (where) *where = "first difference at (" + std::to_string(x) + ", " + std::to_string(y) + ")";
        return false;
      }
    }
  }
  return true;
}

// A one-material model from positions (normals default to +Z, UVs to 0) and triangles.
inline Model make_model(const std::vector<glm::vec3>& positions, const std::vector<uint32_t>& indices,
                        const std::vector<glm::vec2>& uvs = {}, const std::vector<glm::vec3>& normals = {}) {
  Model m;
  m.source = "test";
  m.mesh.positions = positions;
  m.mesh.normals = normals.empty() ? std::vector<glm::vec3>(positions.size(), glm::vec3(0, 0, 1)) : normals;
  m.mesh.uvs = uvs.empty() ? std::vector<glm::vec2>(positions.size(), glm::vec2(0.0f)) : uvs;
  m.mesh.indices = indices;
  m.mesh.triangle_material.assign(indices.size() / 3, 0);
  m.materials.push_back(Material{});
  m.update_bounds();
  return m;
}

}  // namespace tr::test
