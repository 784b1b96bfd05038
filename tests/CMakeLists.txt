find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB TILERAST_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# The fuzz target bodies, for the corpus replay (test_fuzz_corpus.cpp).
add_executable(tilerast_tests ${TILERAST_TEST_SOURCES} ${PROJECT_SOURCE_DIR}/fuzz/targets.cpp)
target_link_libraries(tilerast_tests PRIVATE tilerast_core GTest::gtest GTest::gtest_main PkgConfig::STB)
target_compile_definitions(tilerast_tests PRIVATE
  TILERAST_BINARY="$<TARGET_FILE:tilerast>" TILERAST_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
  TILERAST_ASSET_DIR="${TILERAST_ASSET_DIR}"
  TILERAST_FUZZ_CORPUS="${PROJECT_SOURCE_DIR}/fuzz/corpus")
add_dependencies(tilerast_tests tilerast)
gtest_discover_tests(tilerast_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
