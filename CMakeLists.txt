cmake_minimum_required(VERSION 3.25)
project(tilerast VERSION 0.1.0 LANGUAGES CXX)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(Warnings)
include(IsaFlags)

option(TILERAST_BUILD_TESTS "Build the GoogleTest suite" ON)
option(TILERAST_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(TILERAST_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (clang++ only; see fuzz/run.sh)" OFF)

find_package(glm REQUIRED)
find_package(tinyobjloader REQUIRED)
find_package(TBB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
find_package(Threads REQUIRED)

set(TILERAST_ASSET_DIR ${CMAKE_CURRENT_SOURCE_DIR}/assets)

add_subdirectory(core)
add_subdirectory(simd)
add_subdirectory(demo)
if(TILERAST_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TILERAST_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(TILERAST_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# `cmake --install build/release [--prefix DIR]`: the program, and the assets where it looks for them
# (<prefix>/share/tilerast/assets beside <prefix>/bin; see default_asset_dir in
# core/scene/canonical_scenes.h); the library, its headers and its CMake package (tilerast::tilerast).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS tilerast RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY assets/ DESTINATION ${CMAKE_INSTALL_DATADIR}/tilerast/assets)
install(TARGETS tilerast_core EXPORT tilerastTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY core/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tilerast FILES_MATCHING PATTERN "*.h")
set(TILERAST_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/tilerast)
install(EXPORT tilerastTargets NAMESPACE tilerast:: DESTINATION ${TILERAST_CMAKE_DIR})
configure_package_config_file(cmake/tilerastConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/tilerastConfig.cmake
                              INSTALL_DESTINATION ${TILERAST_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/tilerastConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/tilerastConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/tilerastConfigVersion.cmake
        DESTINATION ${TILERAST_CMAKE_DIR})
# And a pkg-config file (tilerast.pc) beside it, its prefix found from where it lies: one ".." for
# each part of <libdir>/pkgconfig. (Linking by hand with -ltinyobjloader instead of the double
# build the library uses had crashed at run time.)
string(REGEX REPLACE "[^/]+" ".." TILERAST_PC_UP "${CMAKE_INSTALL_LIBDIR}/pkgconfig")
configure_file(cmake/tilerast.pc.in ${CMAKE_CURRENT_BINARY_DIR}/tilerast.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/tilerast.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
