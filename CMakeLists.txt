cmake_minimum_required(VERSION 3.18)
project(vslcuts VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(VSLCUTS_BUILD_TESTS "Build the GoogleTest suite" ON)
option(VSLCUTS_BUILD_BENCH "Build the benchmarks" ON)

find_package(embree 3 REQUIRED)
find_package(flann REQUIRED)
find_package(OpenEXR 3 REQUIRED)
find_package(glm REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(TBB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)

add_subdirectory(lib)
add_subdirectory(cli)
if(VSLCUTS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(VSLCUTS_BUILD_BENCH)
  add_subdirectory(bench)
endif()

include(CMakePackageConfigHelpers)
install(EXPORT vslcutsTargets NAMESPACE vslcuts:: DESTINATION lib/cmake/vslcuts)
configure_package_config_file(cmake/vslcutsConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/vslcutsConfig.cmake INSTALL_DESTINATION lib/cmake/vslcuts)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/vslcutsConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/vslcutsConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/vslcutsConfigVersion.cmake DESTINATION lib/cmake/vslcuts)
