# Side-by-side peer comparison with Mesa's llvmpipe (OpenGL 3.3 core on the CPU through EGL
# surfaceless). Optional: without EGL + libOpenGL (Debian: libegl-dev libegl-mesa0 libgl1-mesa-dri
# libgl-dev libopengl-dev) everything here is skipped and the rest of the build is unaffected.
# Whether the GL found at run time really is llvmpipe is checked at run time (GL_RENDERER).
find_package(OpenGL QUIET COMPONENTS OpenGL EGL)
if(NOT (TARGET OpenGL::OpenGL AND TARGET OpenGL::EGL))
  message(STATUS "tilerast peer: EGL/libOpenGL not found; tilerast_peer and tilerast_peer_tests are not built")
  return()
endif()
message(STATUS "tilerast peer: EGL + libOpenGL found; building tilerast_peer (llvmpipe comparison)")

add_library(tilerast_gl_peer STATIC gl_peer.cpp)
target_include_directories(tilerast_gl_peer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tilerast_gl_peer PUBLIC tilerast_core PRIVATE OpenGL::OpenGL OpenGL::EGL)

add_executable(tilerast_peer peer_main.cpp)
target_link_libraries(tilerast_peer PRIVATE tilerast_gl_peer tilerast_core)

find_package(GTest QUIET)
if(TARGET GTest::gtest AND TARGET GTest::gtest_main)
  include(GoogleTest)
  add_executable(tilerast_peer_tests test_peer_llvmpipe.cpp)
  target_link_libraries(tilerast_peer_tests PRIVATE tilerast_gl_peer tilerast_core GTest::gtest GTest::gtest_main)
  if(COMMAND gtest_discover_tests AND TILERAST_BUILD_TESTS)
    gtest_discover_tests(tilerast_peer_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
else()
  message(STATUS "tilerast peer: GoogleTest not found; tilerast_peer_tests is not built")
endif()
