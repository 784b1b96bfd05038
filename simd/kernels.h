#pragma once
// Entry points of the per-ISA kernels (simd/raster_<isa>.cpp, each compiling kernel.inl).
#include "pipeline/raster.h"

namespace tr {
namespace sse41 { void raster_tile(const TileWork& work, RasterCounters& counters); }
namespace avx2 { void raster_tile(const TileWork& work, RasterCounters& counters); }
namespace avx512 { void raster_tile(const TileWork& work, RasterCounters& counters); }
}  // namespace tr
