find_package(benchmark REQUIRED)
file(GLOB TILERAST_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(tilerast_bench ${TILERAST_BENCH_SOURCES})
target_link_libraries(tilerast_bench PRIVATE tilerast_core benchmark::benchmark benchmark::benchmark_main)
