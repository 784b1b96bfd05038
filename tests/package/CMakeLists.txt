# A project of its own that uses an installed tilerast through its CMake package, as another program
# would: .ci/run installs tilerast into a temporary prefix, builds this against it
# (-DCMAKE_PREFIX_PATH=<prefix>) and compares its PNG with `tilerast render`'s, byte for byte.
# (Not part of the main build: tests/CMakeLists.txt takes only the .cpp files beside it.)
cmake_minimum_required(VERSION 3.25)
project(tilerast_package_test LANGUAGES CXX)
find_package(tilerast 0.1 REQUIRED)
add_executable(render_spot render_spot.cpp)
target_link_libraries(render_spot PRIVATE tilerast::tilerast)
