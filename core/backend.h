#pragma once
// Raster backends and their selection. The kernels live in simd/ (one source compiled per ISA);
// this header is what the rest of the program sees.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/band_cull.h"
#include "pipeline/raster.h"
#include "pipeline/setup_quad.h"
#include "pipeline/vertex_stage.h"

namespace tr {

enum class Backend { Scalar, Sse41, Avx2, Avx512 };

const char* backend_name(Backend b);
std::optional<Backend> parse_backend(std::string_view name);  // scalar|sse41|avx2|avx512
bool backend_supported(Backend b);                             // compiled in and the CPU has it
Backend best_backend();
std::vector<Backend> supported_backends();                     // scalar first
RasterTileFn backend_raster_fn(Backend b);                    // requires backend_supported(b)
VertexKernels backend_vertex_kernels(Backend b);               // the vertex loops that go with it
SetupQuadFn backend_setup_quad(Backend b);                     // its four-lane setup, or null
BandCullFn backend_band_cull(Backend b);                       // its first tests 16 at a time, or null
std::string cpu_isa_summary();                                 // e.g. "sse4.1 avx2 avx512f ..."

}  // namespace tr
