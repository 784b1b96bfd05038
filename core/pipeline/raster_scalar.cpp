// The scalar reference rasterizer: exact scanline spans (edge_walk.h), then one fragment at a time
// with the reference arithmetic (shade_scalar.h). Specialised at compile time on the shading
// mode, texturing, projection and point lights, so the pixel loop has no branch on settings.
#include <algorithm>

#include "pipeline/draw_dispatch.h"
#include "pipeline/edge_walk.h"
#include "pipeline/raster.h"
#include "pipeline/shade_scalar.h"

namespace tr {
namespace {

using ref::channel_byte;
using ref::kInv255;

template <ShadingMode Mode, TexFilter Tex, bool Perspective, bool PointLights>
struct Fragment {
  // Shades the fragment at (x, y) whose depth-plane value is z; `rows` holds the attribute planes
  // already evaluated at this row (plane_row), `pl` the planes.
  static uint32_t shade(const DrawState& ds, const Plane* pl, const float* rows, float fx, float z) {
    const float recip = Perspective ? 1.0f / z : 1.0f;
    auto attr = [&](int i) {
      const float a = rows[i] + pl[i].dx * fx;
      return Perspective ? a * recip : a;
    };
    float base[3];
    if constexpr (Tex == TexFilter::Nearest) {
      const uint32_t texel = ref::sample_nearest(ds, attr(ds.uv_plane), attr(ds.uv_plane + 1));
      if constexpr (Mode == ShadingMode::Unlit) return texel | 0xff000000u;
      base[0] = static_cast<float>(texel & 0xff) * kInv255;
      base[1] = static_cast<float>((texel >> 8) & 0xff) * kInv255;
      base[2] = static_cast<float>((texel >> 16) & 0xff) * kInv255;
    } else if constexpr (Tex == TexFilter::Bilinear) {
      ref::sample_bilinear(ds, attr(ds.uv_plane), attr(ds.uv_plane + 1), base);
      if constexpr (Mode == ShadingMode::Unlit) {  // the filtered colour itself, rounded
        return channel_byte(base[0], 1.0f) | (channel_byte(base[1], 1.0f) << 8) | (channel_byte(base[2], 1.0f) << 16) | 0xff000000u;
      }
    } else {
      if constexpr (Mode == ShadingMode::Unlit) return ds.base_packed;
      base[0] = ds.base[0];
      base[1] = ds.base[1];
      base[2] = ds.base[2];
    }
    float k[3];
    if constexpr (Mode == ShadingMode::Flat) {
      const Plane& f = pl[ds.light_plane];
      k[0] = f.c;
      k[1] = f.dx;
      k[2] = f.dy;
    } else if constexpr (Mode == ShadingMode::Gouraud) {
      k[0] = attr(ds.light_plane);
      k[1] = attr(ds.light_plane + 1);
      k[2] = attr(ds.light_plane + 2);
    } else if constexpr (Mode == ShadingMode::Phong) {
      // The normal's length cancels in the Lambert term, so n/w is used without the 1/(1/w).
      const int np = ds.normal_plane;
      const float n[3] = {rows[np] + pl[np].dx * fx, rows[np + 1] + pl[np + 1].dx * fx, rows[np + 2] + pl[np + 2].dx * fx};
      float p[3] = {0.0f, 0.0f, 0.0f};
      if constexpr (PointLights) {
        p[0] = attr(ds.world_plane);
        p[1] = attr(ds.world_plane + 1);
        p[2] = attr(ds.world_plane + 2);
      }
      ref::light_factor(ds, n, p, PointLights, k);
    }
    return channel_byte(base[0], k[0]) | (channel_byte(base[1], k[1]) << 8) | (channel_byte(base[2], k[2]) << 16) |
           0xff000000u;
  }
};

template <ShadingMode Mode, TexFilter Tex, bool Perspective, bool PointLights>
void draw_triangle(const ScreenTriangle& t, const DrawState& ds, const RasterTarget& rt, const TileRect& rect,
                   bool full_tile, RasterCounters& counters) {
  using F = Fragment<Mode, Tex, Perspective, PointLights>;
  const int y_begin = std::max<int>(t.by0, rect.y0), y_end = std::min<int>(t.by1, rect.y1);
  const int x_lo = std::max<int>(t.bx0, rect.x0), x_hi = std::min<int>(t.bx1, rect.x1);
  if (y_begin >= y_end || x_lo >= x_hi) return;
  const Plane* pl = t.planes();
  const int np = t.plane_count;
  ScanlineWalk walk = full_tile ? ScanlineWalk{} : scanline_walk_start(t, y_begin);
  float rows[kMaxAttributePlanes];
  for (int y = y_begin; y < y_end; ++y) {
    int xb = x_lo, xe = x_hi;
    if (!full_tile) {
      scanline_walk_span(walk, xb, xe);
      scanline_walk_next(walk, t);
      xb = std::max(xb, x_lo);
      xe = std::min(xe, x_hi);
      if (xb >= xe) continue;
    }
    const float zrow = plane_row(t.depth, y, t.by0);
    for (int i = 0; i < np; ++i) rows[i] = plane_row(pl[i], y, t.by0);
    uint32_t* color = rt.color + static_cast<std::size_t>(y) * rt.stride;
    float* depth = rt.depth + static_cast<std::size_t>(y) * rt.stride;
    uint32_t* overdraw = rt.overdraw ? rt.overdraw + static_cast<std::size_t>(y) * rt.stride : nullptr;
    counters.pixels_covered += static_cast<uint64_t>(xe - xb);
    for (int x = xb; x < xe; ++x) {
      if (overdraw) ++overdraw[x];
      const float fx = static_cast<float>(x - t.bx0) + 0.5f;
      const float z = zrow + t.depth.dx * fx;
      if (!(z > depth[x])) continue;  // strictly closer wins; ties keep what is there
      depth[x] = z;
      color[x] = F::shade(ds, pl, rows, fx, z);
      ++counters.pixels_shaded;
    }
  }
}

using DrawFn = void (*)(const ScreenTriangle&, const DrawState&, const RasterTarget&, const TileRect&, bool,
                        RasterCounters&);

template <ShadingMode Mode, TexFilter Tex, bool Perspective, bool PointLights>
struct DrawKernel {
  static constexpr DrawFn fn = draw_triangle<Mode, Tex, Perspective, PointLights>;
};

void clear_tile(const TileWork& w) {
  for (int y = w.rect.y0; y < w.rect.y1; ++y) {
    const std::size_t row = static_cast<std::size_t>(y) * w.target.stride;
    std::fill(w.target.color + row + w.rect.x0, w.target.color + row + w.rect.x1, w.clear_color);
    std::fill(w.target.depth + row + w.rect.x0, w.target.depth + row + w.rect.x1, 0.0f);
    if (w.target.overdraw) std::fill(w.target.overdraw + row + w.rect.x0, w.target.overdraw + row + w.rect.x1, 0u);
  }
}

}  // namespace

void raster_tile_scalar(const TileWork& work, RasterCounters& counters) {
  if (work.clear) clear_tile(work);
  const DrawState* last_state = nullptr;
  DrawFn draw = nullptr;
  for (int b = 0; b < work.bin_count; ++b) {
    const BinRange& bin = work.bins[b];
    for (uint32_t i = 0; i < bin.count; ++i) {
      if (i + 16 < bin.count) {  // as the SIMD kernels do (kernel.inl)
        const std::byte* next = reinterpret_cast<const std::byte*>(binned_triangle(bin.arena, bin.refs[i + 16]));
        __builtin_prefetch(next);
        __builtin_prefetch(next + 63);
      }
      const ScreenTriangle* t = binned_triangle(bin.arena, bin.refs[i]);
      const DrawState* ds = &work.draws[t->draw];
      if (ds != last_state) {
        draw = select_draw<DrawKernel>(*ds);
        last_state = ds;
      }
      draw(*t, *ds, work.target, work.rect, (bin.refs[i] & kBinFullTile) != 0, counters);
    }
  }
}

}  // namespace tr
