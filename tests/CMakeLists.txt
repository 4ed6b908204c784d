find_package(GTest REQUIRED)
file(GLOB VSLCUTS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(vslcuts_tests ${VSLCUTS_TEST_SOURCES} test_util.cpp test_gltf.cpp)
target_compile_options(vslcuts_tests PRIVATE -Wall -Wextra -Wno-unused-parameter)
target_link_libraries(vslcuts_tests PRIVATE vslcuts::vslcuts GTest::gtest GTest::gtest_main OpenEXR::OpenEXR PkgConfig::STB)
target_compile_definitions(vslcuts_tests PRIVATE
  VSLCUTS_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
  VSLCUTS_SCENE_DATA="${PROJECT_SOURCE_DIR}/data"
  VSLCUTS_CLI="$<TARGET_FILE:vslcuts_cli>")
add_dependencies(vslcuts_tests vslcuts_cli)
if(VSLCUTS_SANITIZE)
  target_compile_definitions(vslcuts_tests PRIVATE VSLCUTS_SANITIZED=1)  # test_util.h
endif()
if(VSLCUTS_MPI)
  target_compile_definitions(vslcuts_tests PRIVATE VSLCUTS_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
include(GoogleTest)
gtest_discover_tests(vslcuts_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# Every registered method against its brute force and the path tracer on every data/ scene, at
# 16x16 with 1,000 lights (bench/cross_check.py --tiny). The release build only: the sanitizer
# build runs the same code paths in the tests above.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND AND NOT VSLCUTS_SANITIZE)
  add_test(NAME CrossCheck.EveryMethodOnEveryDataScene
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/bench/cross_check.py --tiny
                   --vslcuts $<TARGET_FILE:vslcuts_cli> --out ${CMAKE_CURRENT_BINARY_DIR}/cross_check)
  # Serial: it runs two renders at once itself, and the MPI tests time their ranks.
  set_tests_properties(CrossCheck.EveryMethodOnEveryDataScene PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE)
endif()

# Every method on every built-in scene gives the pixels recorded in tests/data/image_hashes.json
# (scripts/check_identical.py --against: 100 renders at 24x24, about 40 s). Exit 77, a skip that
# says why, on a machine or build whose fingerprint (CPU model and ISA flags, compiler, build type,
# glibc, Embree) is not the record's. A change that alters images on purpose re-records (the
# script's docstring). The release build only, as the record is.
if(Python3_Interpreter_FOUND AND NOT VSLCUTS_SANITIZE)
  add_test(NAME Images.BitIdenticalToTheRecord
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_identical.py $<TARGET_FILE:vslcuts_cli>
                   --against ${CMAKE_CURRENT_SOURCE_DIR}/data/image_hashes.json)
  set_tests_properties(Images.BitIdenticalToTheRecord PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()

# The CLI reference names every option of every command's --help, and the docs' links resolve
# inside the clone (scripts/check_docs.py).
if(Python3_Interpreter_FOUND)
  add_test(NAME Docs.MatchTheCode COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_docs.py
           $<TARGET_FILE:vslcuts_cli> ${PROJECT_SOURCE_DIR})
endif()

# Every C++ file formatted by the committed .clang-format (scripts/check_format.py; --fix
# formats them). Once, in the release build.
find_program(VSLCUTS_CLANG_FORMAT NAMES clang-format clang-format-14)
if(Python3_Interpreter_FOUND AND NOT VSLCUTS_SANITIZE)
  if(VSLCUTS_CLANG_FORMAT)
    add_test(NAME Format.ClangFormat COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_format.py
             ${VSLCUTS_CLANG_FORMAT} ${PROJECT_SOURCE_DIR})
  else()
    message(WARNING "clang-format not found (Debian: apt-get install clang-format): the format test is left out")
  endif()
endif()

# No file of lib/ includes a layer above its own (scripts/check_layers.py).
if(Python3_Interpreter_FOUND)
  add_test(NAME Layers.IncludesGoDown COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_layers.py
           ${PROJECT_SOURCE_DIR}/lib)
endif()

# find_package(vslcuts) for a C++ user: the build installed into a prefix and a small program
# built against it (tests/consumer). The release build only: the sanitizer build's libraries
# would need the sanitizer runtime in the consumer too.
if(NOT VSLCUTS_SANITIZE)
  add_test(NAME Install.Consumer
           COMMAND ${PROJECT_SOURCE_DIR}/tests/consumer/check.sh ${CMAKE_BINARY_DIR} $<TARGET_FILE:vslcuts_cli>)
  set_tests_properties(Install.Consumer PROPERTIES TIMEOUT 600)
endif()
