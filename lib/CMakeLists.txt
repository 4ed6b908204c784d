file(GLOB_RECURSE VSLCUTS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(NOT VSLCUTS_MPI)
  list(FILTER VSLCUTS_SOURCES EXCLUDE REGEX "process_group_mpi\\.cpp$")
endif()
file(GLOB_RECURSE VSLCUTS_HEADERS CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} *.h)
# A layer's *_internal.h is shared by the .cpp files of one component only: not installed.
list(FILTER VSLCUTS_HEADERS EXCLUDE REGEX "_internal\\.h$")
file(GLOB VSLCUTS_BUILTIN_SCENES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/data/*.gltf)

set(BUILTIN_CPP ${CMAKE_CURRENT_BINARY_DIR}/builtin_data.cpp)
add_custom_command(OUTPUT ${BUILTIN_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${BUILTIN_CPP} -DDIR=${PROJECT_SOURCE_DIR}/data
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_scenes.cmake
  DEPENDS ${VSLCUTS_BUILTIN_SCENES} ${PROJECT_SOURCE_DIR}/cmake/embed_scenes.cmake
  COMMENT "Embedding built-in scenes")

# One static library per layer, each linking the layer below it (and so every lower one): core,
# image, material, scene, manylight, integrator, study. A header may include only its own layer
# and the ones below (scripts/check_layers.py, a test). `vslcuts` is all of them.
set(VSLCUTS_LAYERS core image material scene manylight integrator study)
set(VSLCUTS_LAYER_TARGETS "")
set(below "")
foreach(layer ${VSLCUTS_LAYERS})
  set(srcs ${VSLCUTS_SOURCES})
  list(FILTER srcs INCLUDE REGEX "/lib/${layer}/[^/]*\\.cpp$")
  if(layer STREQUAL "scene")
    list(APPEND srcs ${BUILTIN_CPP})
  endif()
  add_library(vslcuts_${layer} STATIC ${srcs})
  target_include_directories(vslcuts_${layer} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
    $<INSTALL_INTERFACE:include> $<INSTALL_INTERFACE:include/vslcuts>)
  target_compile_features(vslcuts_${layer} PUBLIC cxx_std_17)
  target_compile_options(vslcuts_${layer} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  target_link_libraries(vslcuts_${layer} PUBLIC ${below} embree glm::glm TBB::tbb nlohmann_json::nlohmann_json)
  list(APPEND VSLCUTS_LAYER_TARGETS vslcuts_${layer})
  set(below vslcuts_${layer})
endforeach()
target_link_libraries(vslcuts_image PRIVATE OpenEXR::OpenEXR PkgConfig::STB)
target_link_libraries(vslcuts_scene PRIVATE TinyGLTF::TinyGLTF OpenEXR::OpenEXR PkgConfig::STB)
target_link_libraries(vslcuts_manylight PRIVATE flann::flann_cpp)
target_link_libraries(vslcuts_study PRIVATE PkgConfig::STB)
if(VSLCUTS_MPI)
  target_link_libraries(vslcuts_core PRIVATE MPI::MPI_CXX)
  target_compile_definitions(vslcuts_core PRIVATE VSLCUTS_HAVE_MPI)
endif()

add_library(vslcuts INTERFACE)
add_library(vslcuts::vslcuts ALIAS vslcuts)
target_link_libraries(vslcuts INTERFACE vslcuts_study)

install(TARGETS vslcuts ${VSLCUTS_LAYER_TARGETS} EXPORT vslcutsTargets
  LIBRARY DESTINATION lib ARCHIVE DESTINATION lib RUNTIME DESTINATION bin)
foreach(h ${VSLCUTS_HEADERS})
  get_filename_component(d ${h} DIRECTORY)
  install(FILES ${h} DESTINATION include/vslcuts/${d})
endforeach()
