# SIMD rasterization kernels: one width-neutral kernel source, compiled once per ISA with that
# ISA's flags, plus the CPUID dispatch (compiled for the baseline).
add_library(tilerast_simd STATIC dispatch.cpp)
target_include_directories(tilerast_simd PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tilerast_simd PUBLIC tilerast_core)
