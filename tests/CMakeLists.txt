find_package(GTest REQUIRED)
file(GLOB VSLCUTS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(vslcuts_tests ${VSLCUTS_TEST_SOURCES} test_util.cpp)
target_compile_options(vslcuts_tests PRIVATE -Wall -Wextra -Wno-unused-parameter)
target_link_libraries(vslcuts_tests PRIVATE vslcuts::vslcuts GTest::gtest GTest::gtest_main OpenEXR::OpenEXR PkgConfig::STB)
target_compile_definitions(vslcuts_tests PRIVATE
  VSLCUTS_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
  VSLCUTS_SCENE_DATA="${PROJECT_SOURCE_DIR}/data"
  VSLCUTS_CLI="$<TARGET_FILE:vslcuts_cli>")
add_dependencies(vslcuts_tests vslcuts_cli)
if(VSLCUTS_MPI)
  target_compile_definitions(vslcuts_tests PRIVATE VSLCUTS_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
include(GoogleTest)
gtest_discover_tests(vslcuts_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
