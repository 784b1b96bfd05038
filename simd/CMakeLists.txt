# SIMD rasterization kernels: one width-neutral kernel source (kernel.inl), compiled once per ISA
# in its own translation unit with that ISA's flags, the AVX2 vertex loops, the four-lane setup
# (setup_quad.inl, compiled for AVX2 and for AVX-512), the banded cull pass for AVX-512, plus the CPUID
# dispatch (baseline flags).
# An object library: its objects go into tilerast_core, so the core can call the dispatch.
add_library(tilerast_simd OBJECT dispatch.cpp raster_sse41.cpp raster_avx2.cpp raster_avx512.cpp vertex_avx2.cpp
            setup_avx2.cpp setup_avx512.cpp band_cull_avx512.cpp)
tilerast_isa_source(raster_sse41.cpp SSE41)
tilerast_isa_source(raster_avx2.cpp AVX2)
tilerast_isa_source(raster_avx512.cpp AVX512)
tilerast_isa_source(vertex_avx2.cpp AVX2)
tilerast_isa_source(setup_avx2.cpp AVX2)
tilerast_isa_source(setup_avx512.cpp AVX512)
tilerast_isa_source(band_cull_avx512.cpp AVX512)
# The kernel's row terms (RowTerms::rows in kernel.inl) are left unset on purpose until a row's
# first block or span writes them (zeroing them cost 9% of sphere's raster); where GCC 12 inlines
# deeply (the sanitize preset's -O2) it cannot follow that and reports them as maybe used
# uninitialized, in the AVX2 build of the kernel only. The SSE4.1 build of the same source keeps
# the warning (the AVX-512 one has it off for its own reason, cmake/IsaFlags.cmake).
set_property(SOURCE raster_avx2.cpp APPEND PROPERTY
             COMPILE_OPTIONS $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
target_include_directories(tilerast_simd PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/core)
target_link_libraries(tilerast_simd PRIVATE tilerast_options glm::glm)
