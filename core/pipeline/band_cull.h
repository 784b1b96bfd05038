#pragma once
// The cull pass of a banded frame (cull_for_bands, primitive_stage.h) sixteen triangles at a time,
// for the avx512 backend (simd/band_cull_avx512.cpp, chosen with the backend: backend_band_cull).
// For a group of 16 triangles it decides what cull_for_bands decides for each, in the same order
// (invalid, outside, to be clipped, zero area, facing), and lists them for the bands exactly as it
// does, each band's list in triangle order; a group it cannot list that way (a triangle to set up
// whose rows reach more than two tile rows) it leaves to the scalar pass. With one band it lists
// what passes the early tests of an unbanded frame (run_primitive_stage). Every band of a banded
// frame runs the pass over its share of the triangles before it sets up any, so on two threads
// the pass is a fixed part of each band's frame: bunny-1080p's about 0.2 of 1.35 ms before it.
#include <cstddef>
#include <cstdint>

#include "setup.h"

namespace tr {

inline constexpr int kBandCullLanes = 16;
// The most bands, and tile rows, a group is listed for (more: the scalar pass).
inline constexpr int kBandCullMaxBands = 16;
inline constexpr int kBandCullMaxRows = 1024;

struct BandCullInput {
  const uint32_t* indices = nullptr;         // the mesh's, three per triangle
  const uint32_t* outcodes = nullptr;        // the vertex buffer's
  const ProjectedVertex* screen = nullptr;   // valid where the outcode has no kOutClip or kVertexInvalid
  uint32_t vertices = 0;                     // an index from it on is read as vertex `vertices`, invalid
  const int32_t* band_of_row = nullptr;      // the band of each tile row, at least 32 entries (one band: none)
  int rows = 0, height = 0, shift = 0;       // tile rows, the frame's pixel rows, log2 of the tile size
  int bands = 0;
  bool cull_back = false, cull_front = false;
};

// What the early tests rejected, counted (EarlyTests' counters).
struct EarlyCounts {
  uint64_t invalid = 0, outside = 0, degenerate = 0, backface = 0;
};

// Triangles [tri, tri + 16): writes band b's entries at lists[b] (count[b] of them; it may write
// all 16 lanes there) and adds what it rejected to `counts`; or returns false, having written and
// counted nothing.
using BandCullFn = bool (*)(const BandCullInput& in, std::size_t tri, uint32_t* const* lists, unsigned* count,
                            EarlyCounts& counts);

}  // namespace tr
