// The four-lane setup (setup_quad.inl) compiled for avx512 (this file alone gets that ISA's flags; see
// cmake/IsaFlags.cmake).
#include <immintrin.h>

#include <cstddef>
#include <type_traits>

#include "kernels.h"
#include "pipeline/fixed_point.h"

#ifndef __AVX512F__
#error "setup_avx512.cpp needs -mavx512f"
#endif

namespace tr::avx512 {
#include "setup_quad.inl"
}  // namespace tr::avx512
