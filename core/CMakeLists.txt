# The tilerast library. Sources are picked up by directory (scene/, pipeline/, present/, util/ and
# the renderer at the top) so that adding a stage is adding a file. The SIMD kernels and their
# dispatch (simd/, an object library) are compiled into it.
include(GNUInstallDirs)
file(GLOB_RECURSE TILERAST_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(tilerast_core STATIC ${TILERAST_CORE_SOURCES} $<TARGET_OBJECTS:tilerast_simd>)
# Installed (cmake --install) as libtilerast.a with its headers under include/tilerast, and found by
# other projects with find_package(tilerast) as tilerast::tilerast (tests/package builds one).
add_library(tilerast::tilerast ALIAS tilerast_core)
set_target_properties(tilerast_core PROPERTIES OUTPUT_NAME tilerast EXPORT_NAME tilerast)
# Installed, the headers are included as <tilerast/renderer.h>. Among themselves they include each
# other by paths relative to their own ("../pipeline/framebuffer.h"), so that include/tilerast is
# not on a user's include path: its "scene/camera.h" or "renderer.h" had met the user's own.
target_include_directories(tilerast_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                                $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(tilerast_core PUBLIC cxx_std_20)
# tilerast_options (warnings, the floating-point contract) for this project's own targets only.
target_link_libraries(tilerast_core
  PUBLIC $<BUILD_INTERFACE:tilerast_options> glm::glm TBB::tbb
  PRIVATE tinyobjloader::tinyobjloader_double PkgConfig::STB Threads::Threads)
# The GLM settings change its types, so whoever includes the headers must have them too.
target_compile_definitions(tilerast_core PUBLIC GLM_FORCE_XYZW_ONLY GLM_ENABLE_EXPERIMENTAL
  PRIVATE TILERAST_ASSET_DIR="${TILERAST_ASSET_DIR}")
