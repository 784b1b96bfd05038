// Backend selection: what was compiled in, what the CPU (and OS) support, and the kernel entry
// points. Compiled for the x86-64 baseline; only the kernel translation units use wider ISAs.
#include <string>

#include "backend.h"
#include "kernels.h"

namespace tr {

const char* backend_name(Backend b) {
  switch (b) {
    case Backend::Scalar: return "scalar";
    case Backend::Sse41: return "sse41";
    case Backend::Avx2: return "avx2";
    case Backend::Avx512: return "avx512";
  }
  return "?";
}

std::optional<Backend> parse_backend(std::string_view name) {
  for (Backend b : {Backend::Scalar, Backend::Sse41, Backend::Avx2, Backend::Avx512}) {
    if (name == backend_name(b)) return b;
  }
  return std::nullopt;
}

bool backend_supported(Backend b) {
  __builtin_cpu_init();
  switch (b) {
    case Backend::Scalar: return true;
    case Backend::Sse41: return __builtin_cpu_supports("sse4.1");
    case Backend::Avx2: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("bmi2");
    case Backend::Avx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
             __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("bmi2");
  }
  return false;
}

std::vector<Backend> supported_backends() {
  std::vector<Backend> out;
  for (Backend b : {Backend::Scalar, Backend::Sse41, Backend::Avx2, Backend::Avx512}) {
    if (backend_supported(b)) out.push_back(b);
  }
  return out;
}

Backend best_backend() { return supported_backends().back(); }

RasterTileFn backend_raster_fn(Backend b) {
  switch (b) {
    case Backend::Scalar: return raster_tile_scalar;
    case Backend::Sse41: return sse41::raster_tile;
    case Backend::Avx2: return avx2::raster_tile;
    case Backend::Avx512: return avx512::raster_tile;
  }
  return raster_tile_scalar;
}

VertexKernels backend_vertex_kernels(Backend b) {
  // (No AVX-512 version of the vertex loops is written: the avx512 backend uses the AVX2 ones.)
  if (b == Backend::Avx2 || b == Backend::Avx512) return {avx2::vertex_positions, avx2::vertex_normals};
  return {};
}

SetupQuadFn backend_setup_quad(Backend b) {
  if (b == Backend::Avx512) return avx512::setup_quad;
  if (b == Backend::Avx2) return avx2::setup_quad;
  return nullptr;
}

BandCullFn backend_band_cull(Backend b) {
  // (AVX-512 only: built for AVX2, two halves of eight lanes, the same pass took 305 us against the
  // scalar one's 356 on bunny and was 16% slower on sphere, performance log "Session 19". The other
  // backends run the scalar pass.)
  return b == Backend::Avx512 ? avx512::band_cull16 : nullptr;
}

std::string cpu_isa_summary() {
  __builtin_cpu_init();
  std::string s;
  auto add = [&](const char* name, bool has) {
    if (!has) return;
    if (!s.empty()) s += ' ';
    s += name;
  };
  add("sse4.1", __builtin_cpu_supports("sse4.1"));
  add("sse4.2", __builtin_cpu_supports("sse4.2"));
  add("avx", __builtin_cpu_supports("avx"));
  add("avx2", __builtin_cpu_supports("avx2"));
  add("fma", __builtin_cpu_supports("fma"));
  add("bmi2", __builtin_cpu_supports("bmi2"));
  add("avx512f", __builtin_cpu_supports("avx512f"));
  add("avx512bw", __builtin_cpu_supports("avx512bw"));
  add("avx512dq", __builtin_cpu_supports("avx512dq"));
  add("avx512vl", __builtin_cpu_supports("avx512vl"));
  return s;
}

}  // namespace tr
