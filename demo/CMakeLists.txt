file(GLOB TILERAST_DEMO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(tilerast ${TILERAST_DEMO_SOURCES})
target_link_libraries(tilerast PRIVATE tilerast_core CLI11::CLI11 PkgConfig::STB)
target_compile_definitions(tilerast PRIVATE TILERAST_VERSION="${PROJECT_VERSION}")  # tilerast --version
