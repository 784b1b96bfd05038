# SIMD rasterization kernels: one width-neutral kernel source (kernel.inl), compiled once per ISA
# in its own translation unit with that ISA's flags, the AVX2 vertex loops and four-lane setup, plus the CPUID dispatch
# (baseline flags).
# An object library: its objects go into tilerast_core, so the core can call the dispatch.
add_library(tilerast_simd OBJECT dispatch.cpp raster_sse41.cpp raster_avx2.cpp raster_avx512.cpp vertex_avx2.cpp
            setup_avx2.cpp)
tilerast_isa_source(raster_sse41.cpp SSE41)
tilerast_isa_source(raster_avx2.cpp AVX2)
tilerast_isa_source(raster_avx512.cpp AVX512)
tilerast_isa_source(vertex_avx2.cpp AVX2)
tilerast_isa_source(setup_avx2.cpp AVX2)
target_include_directories(tilerast_simd PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/core)
target_link_libraries(tilerast_simd PRIVATE tilerast_options glm::glm)
