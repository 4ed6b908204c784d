file(GLOB_RECURSE VSLCUTS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(NOT VSLCUTS_MPI)
  list(FILTER VSLCUTS_SOURCES EXCLUDE REGEX "cluster_mpi\\.cpp$")
endif()
file(GLOB_RECURSE VSLCUTS_HEADERS CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} *.h)
file(GLOB VSLCUTS_BUILTIN_SCENES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/data/*.gltf)

set(BUILTIN_CPP ${CMAKE_CURRENT_BINARY_DIR}/builtin_data.cpp)
add_custom_command(OUTPUT ${BUILTIN_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${BUILTIN_CPP} -DDIR=${PROJECT_SOURCE_DIR}/data
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_scenes.cmake
  DEPENDS ${VSLCUTS_BUILTIN_SCENES} ${PROJECT_SOURCE_DIR}/cmake/embed_scenes.cmake
  COMMENT "Embedding built-in scenes")

add_library(vslcuts ${VSLCUTS_SOURCES} ${BUILTIN_CPP})
add_library(vslcuts::vslcuts ALIAS vslcuts)
target_include_directories(vslcuts PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:include> $<INSTALL_INTERFACE:include/vslcuts>)
target_compile_features(vslcuts PUBLIC cxx_std_17)
target_compile_options(vslcuts PRIVATE -Wall -Wextra -Wno-unused-parameter)
target_link_libraries(vslcuts
  PUBLIC embree glm::glm TBB::tbb nlohmann_json::nlohmann_json
  PRIVATE TinyGLTF::TinyGLTF OpenEXR::OpenEXR PkgConfig::STB flann::flann_cpp)

if(VSLCUTS_MPI)
  target_link_libraries(vslcuts PRIVATE MPI::MPI_CXX)
  target_compile_definitions(vslcuts PRIVATE VSLCUTS_HAVE_MPI)
endif()

install(TARGETS vslcuts EXPORT vslcutsTargets
  LIBRARY DESTINATION lib ARCHIVE DESTINATION lib RUNTIME DESTINATION bin)
foreach(h ${VSLCUTS_HEADERS})
  get_filename_component(d ${h} DIRECTORY)
  install(FILES ${h} DESTINATION include/vslcuts/${d})
endforeach()
