add_executable(vslcuts_cli main.cpp options.cpp commands_render.cpp commands_study.cpp commands_compare.cpp
  commands_info.cpp)
set_target_properties(vslcuts_cli PROPERTIES OUTPUT_NAME vslcuts)
target_compile_options(vslcuts_cli PRIVATE -Wall -Wextra)
target_link_libraries(vslcuts_cli PRIVATE vslcuts::vslcuts CLI11::CLI11)
install(TARGETS vslcuts_cli RUNTIME DESTINATION bin)
