// The raster kernel compiled for sse41 (this file alone gets that ISA's flags; see cmake/IsaFlags.cmake).
#include "isa_sse41.h"
// Headers the kernel needs, included here at file scope, before the kernel's namespace.
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "kernels.h"
#include "pipeline/draw_dispatch.h"
#include "pipeline/edge_function.h"
#include "pipeline/edge_walk.h"
#include "pipeline/raster.h"

namespace tr::sse41 {
#include "kernel.inl"
}  // namespace tr::sse41
