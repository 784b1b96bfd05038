#pragma once
// The contract between binning and every raster backend (scalar reference and SIMD kernels): a
// tile to fill, the triangles binned to it in submission order, and where to write.
// Plain data only, so that SIMD translation units can include it without pulling in code.
#include <cstddef>
#include <cstdint>

#include "draw_state.h"
#include "screen_triangle.h"

namespace tr {

struct TileRect {
  int x0, y0, x1, y1;  // pixels, [x0, x1) x [y0, y1), inside the frame
};

struct RasterTarget {
  uint32_t* color;     // row y starts at color + y * stride
  float* depth;
  uint32_t* overdraw;  // null unless overdraw counting is on
  int stride;          // pixels, a multiple of 16
};

// A bin reference: the triangle's byte offset in its chunk's arena in 16-byte granules (bits 0-30),
// and bit 31 set when the triangle covers every pixel of the tile (no coverage test needed).
inline constexpr uint32_t kBinFullTile = 0x80000000u;
// (static: the SIMD kernels call it too, and internal linkage keeps each ISA's copy its own, as in
// edge_walk.h.)
static inline const ScreenTriangle* binned_triangle(const std::byte* arena, uint32_t ref) {
  return reinterpret_cast<const ScreenTriangle*>(arena + static_cast<std::size_t>(ref & ~kBinFullTile) * 16u);
}

// The references one geometry chunk binned to this tile. A tile replays chunk 0, chunk 1, ... so
// triangles are drawn in submission order whatever thread produced them.
struct BinRange {
  const std::byte* arena;
  const uint32_t* refs;
  uint32_t count;
};

// Scratch for deferred shading in the SIMD backends (simd/kernel.inl): for tiles of up to
// kDeferredTile pixels a side, a 32-bit word per pixel (what its waiting fragment left; the first
// kDeferredWordBytes), kDeferredValues planes of a float per pixel, then room for
// kDeferredTriangles triangle pointers (when they are used up, a tile shades what waits).
inline constexpr int kDeferredTile = 64, kDeferredValues = 8;
inline constexpr uint32_t kDeferredTriangles = 4096;
inline constexpr std::size_t kDeferredPixels = static_cast<std::size_t>(kDeferredTile) * kDeferredTile;
inline constexpr std::size_t kDeferredWordBytes = kDeferredPixels * sizeof(uint32_t);
// The value planes start a cache line after the words and lie a plane and a line apart, so that a
// pixel's word and values fall in different sets of the L1 cache (16 KiB apart, all of them would
// share the same set of 8 ways with the pixel's depth and colour).
inline constexpr std::size_t kDeferredValueOffset = kDeferredWordBytes + 64;
inline constexpr std::size_t kDeferredPlaneFloats = kDeferredPixels + 16;
inline constexpr std::size_t kDeferredValueBytes = kDeferredPlaneFloats * kDeferredValues * sizeof(float);
inline constexpr std::size_t kTileScratchBytes = kDeferredValueOffset + kDeferredValueBytes + kDeferredTriangles * sizeof(void*);

struct TileWork {
  RasterTarget target;
  TileRect rect;
  const DrawState* draws;
  const BinRange* bins;
  int bin_count;
  uint32_t clear_color;  // the tile pass clears colour to this and depth to 0 first
  bool clear = true;
  // kTileScratchBytes bytes, 64-byte aligned, its first kDeferredWordBytes all zero, for this call
  // alone (one per thread), or null: the SIMD backends then shade each fragment as it is drawn.
  // Those first bytes are left all zero again.
  std::byte* scratch = nullptr;
};

struct RasterCounters {
  uint64_t pixels_covered = 0;  // centres inside a triangle (before the depth test)
  uint64_t pixels_shaded = 0;   // fragments that passed the depth test and were written
};

using RasterTileFn = void (*)(const TileWork&, RasterCounters&);

// The scalar reference: the specification every SIMD backend must match byte for byte.
void raster_tile_scalar(const TileWork& work, RasterCounters& counters);

}  // namespace tr
