# The tilerast library. Sources are picked up by directory (scene/, pipeline/, present/, util/ and
# the renderer at the top) so that adding a stage is adding a file.
file(GLOB_RECURSE TILERAST_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(tilerast_core STATIC ${TILERAST_CORE_SOURCES})
target_include_directories(tilerast_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tilerast_core
  PUBLIC tilerast_options glm::glm TBB::tbb
  PRIVATE tinyobjloader::tinyobjloader PkgConfig::STB Threads::Threads)
target_compile_definitions(tilerast_core PUBLIC GLM_FORCE_XYZW_ONLY GLM_ENABLE_EXPERIMENTAL
  TILERAST_ASSET_DIR="${TILERAST_ASSET_DIR}")
# The SIMD kernels and their dispatch (simd/) are compiled into this library.
target_link_libraries(tilerast_core PRIVATE tilerast_simd)
