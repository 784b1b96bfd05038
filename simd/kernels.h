#pragma once
// Entry points of the per-ISA kernels (simd/raster_<isa>.cpp, each compiling kernel.inl, the
// vertex loops of simd/vertex_avx2.cpp, the setup of simd/setup_<isa>.cpp and the banded cull pass of
// simd/band_cull_avx512.cpp).
#include "pipeline/band_cull.h"
#include "pipeline/raster.h"
#include "pipeline/setup_quad.h"
#include "pipeline/vertex_stage.h"

namespace tr {
namespace sse41 { void raster_tile(const TileWork& work, RasterCounters& counters); }
namespace avx2 {
void raster_tile(const TileWork& work, RasterCounters& counters);
// simd/vertex_avx2.cpp
std::size_t vertex_positions(const Mesh& mesh, const VertexStageParams& p, std::size_t begin, std::size_t end, VertexBuffer& out);
std::size_t vertex_normals(const Mesh& mesh, const VertexStageParams& p, std::size_t begin, std::size_t end, VertexBuffer& out);
// simd/setup_avx2.cpp (setup_quad.inl)
unsigned setup_quad(const SetupQuadSource& src, const SetupQuad& q, std::byte* out, uint32_t bytes);
}  // namespace avx2
namespace avx512 {
void raster_tile(const TileWork& work, RasterCounters& counters);
// simd/setup_avx512.cpp: the same setup as avx2::setup_quad, built for AVX-512
unsigned setup_quad(const SetupQuadSource& src, const SetupQuad& q, std::byte* out, uint32_t bytes);
// simd/band_cull_avx512.cpp (a BandCullFn)
bool band_cull16(const BandCullInput& in, std::size_t tri, uint32_t* const* lists, unsigned* count,
                 EarlyCounts& counts);
}  // namespace avx512
}  // namespace tr
