// The four-lane setup (setup_quad.inl) compiled for avx2 (this file alone gets that ISA's flags; see
// cmake/IsaFlags.cmake).
#include <immintrin.h>

#include <cstddef>
#include <type_traits>

#include "kernels.h"
#include "pipeline/fixed_point.h"

#ifndef __AVX2__
#error "setup_avx2.cpp needs -mavx2"
#endif

namespace tr::avx2 {
#include "setup_quad.inl"
}  // namespace tr::avx2
