# libFuzzer targets (TILERAST_BUILD_FUZZERS=ON, clang only). The whole project must be compiled
# with -fsanitize=fuzzer-no-link,address,undefined for coverage-guided fuzzing of the library;
# fuzz/run.sh configures that. The target bodies (targets.cpp) are also linked into the test suite,
# which replays fuzz/corpus/ without a fuzzer.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "TILERAST_BUILD_FUZZERS needs clang++ (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()
add_library(tilerast_fuzz_targets STATIC targets.cpp)
target_link_libraries(tilerast_fuzz_targets PUBLIC tilerast_core)
foreach(target obj_loader frame presenter)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE tilerast_fuzz_targets)
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
