# Per-ISA compile flags for the SIMD kernels. Each kernel translation unit gets its own flags;
# nothing else in the project is compiled for more than the x86-64 baseline, so the binary runs
# on any x86-64 CPU and dispatch picks the best kernel at start-up.
set(TILERAST_FLAGS_SSE41  -msse4.1)
set(TILERAST_FLAGS_AVX2   -mavx2 -mbmi -mbmi2 -mpopcnt)
# GCC 12's AVX-512 headers build results from _mm512_undefined_*(), which -Wmaybe-uninitialized
# reports inside the intrinsics themselves (a known false positive), so it is off for that file
# (a GCC option: clang, which builds the fuzzers, has no such warning).
set(TILERAST_FLAGS_AVX512 -mavx512f -mavx512bw -mavx512dq -mavx512vl -mavx2 -mbmi -mbmi2 -mpopcnt
    $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized> -Wno-uninitialized)

function(tilerast_isa_source file isa)
  set_source_files_properties(${file} PROPERTIES COMPILE_OPTIONS "${TILERAST_FLAGS_${isa}}")
endfunction()
