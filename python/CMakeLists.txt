# The Python package `vslcuts`: the compiled core _vslcuts (src/module.cpp, pybind11) and the thin
# layer vslcuts/*.py (__init__, plot), laid out in build/python/vslcuts so that PYTHONPATH=build/python
# imports it from a build tree.
pybind11_add_module(_vslcuts MODULE NO_EXTRAS src/module.cpp)  # no LTO: the link stays seconds
target_link_libraries(_vslcuts PRIVATE vslcuts)
target_compile_definitions(_vslcuts PRIVATE VSLCUTS_VERSION="${PROJECT_VERSION}")
# The library's symbols stay inside the module and its calls bind there: a call between two of
# its functions is then direct, as in the CLI's executable, not through the PLT and GOT of a
# shared object (measured: vsl-cuts 2.8% slower in the module without it; docs/benchmarks/python.md).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_link_options(_vslcuts PRIVATE -Wl,--exclude-libs,ALL -Wl,-Bsymbolic)
endif()
set(VSLCUTS_PY_DIR ${CMAKE_BINARY_DIR}/python/vslcuts)
set_target_properties(_vslcuts PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${VSLCUTS_PY_DIR})
foreach(py __init__.py plot.py scene_dict.py)
  configure_file(vslcuts/${py} ${VSLCUTS_PY_DIR}/${py} COPYONLY)
endforeach()
# The type stub, generated from the registry once the module links (make_stub.py never fails).
add_custom_command(TARGET _vslcuts POST_BUILD
                   COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/make_stub.py ${VSLCUTS_PY_DIR}
                   COMMENT "vslcuts: the Python type stub" VERBATIM)

# `cmake --install`: the package into VSLCUTS_PYTHON_INSTALL_DIR under the prefix (default the
# Debian layout, on Debian's sys.path for /usr/local: lib/python3/dist-packages). `pip install .`
# (setup.py) is the other way, into any environment.
set(VSLCUTS_PYTHON_INSTALL_DIR "lib/python3/dist-packages" CACHE STRING
    "Where `cmake --install` puts the Python package, relative to the prefix")
install(TARGETS _vslcuts LIBRARY DESTINATION ${VSLCUTS_PYTHON_INSTALL_DIR}/vslcuts)
install(FILES vslcuts/__init__.py vslcuts/plot.py vslcuts/scene_dict.py ${VSLCUTS_PY_DIR}/__init__.pyi
        DESTINATION ${VSLCUTS_PYTHON_INSTALL_DIR}/vslcuts OPTIONAL)

if(VSLCUTS_BUILD_TESTS)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy, pytest" RESULT_VARIABLE VSLCUTS_PY_TEST_DEPS
                  OUTPUT_QUIET ERROR_QUIET)
  if(VSLCUTS_PY_TEST_DEPS EQUAL 0)
    add_test(NAME Python.Pytest
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
    set_tests_properties(Python.Pytest PROPERTIES
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;VSLCUTS_CLI=$<TARGET_FILE:vslcuts_cli>"
      TIMEOUT 600)
  else()
    message(STATUS "vslcuts: the Python tests need python3-numpy and python3-pytest (not found)")
  endif()
endif()

# The Blender add-on (blender/vslcuts_blender), headless in Debian's Blender, whose Python is the
# interpreter this module is built for (tests/blender/test_addon.py).
if(VSLCUTS_BUILD_TESTS)
  find_program(VSLCUTS_BLENDER blender)
  if(VSLCUTS_BLENDER)
    add_test(NAME Blender.Addon
             COMMAND ${VSLCUTS_BLENDER} -b --factory-startup --python ${PROJECT_SOURCE_DIR}/tests/blender/test_addon.py
                     -- $<TARGET_FILE:vslcuts_cli>)
    set_tests_properties(Blender.Addon PROPERTIES ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python" TIMEOUT 600)
  else()
    message(STATUS "vslcuts: the Blender add-on's test needs Debian's blender (not found)")
  endif()
endif()
