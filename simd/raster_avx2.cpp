// The raster kernel compiled for avx2 (this file alone gets that ISA's flags; see cmake/IsaFlags.cmake).
#include "isa_avx2.h"
// Headers the kernel needs, included here at file scope, before the kernel's namespace.
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "kernels.h"
#include "pipeline/draw_dispatch.h"
#include "pipeline/edge_function.h"
#include "pipeline/edge_walk.h"
#include "pipeline/raster.h"

namespace tr::avx2 {
#include "kernel.inl"
}  // namespace tr::avx2
