# Warnings and the floating-point contract shared by every tilerast target.
add_library(tilerast_options INTERFACE)
target_compile_features(tilerast_options INTERFACE cxx_std_20)
target_compile_options(tilerast_options INTERFACE
  -Wall -Wextra -Wno-missing-field-initializers
  $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local>  # (GCC's spelling; clang, for the fuzzers, has no such option)
  # The bit-exact contract: no fused multiply-add contraction, in every translation unit, so the
  # scalar reference and every SIMD backend round the same operations the same way.
  -ffp-contract=off
  -fno-math-errno)
