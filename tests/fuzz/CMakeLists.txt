# libFuzzer targets (clang, -DVSLCUTS_FUZZ=ON, which also instruments the library for coverage).
# scripts/test.sh runs each for a short time in CI; tests/README.md says how to run them longer.
foreach(target fuzz_gltf fuzz_exr)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE vslcuts::vslcuts OpenEXR::OpenEXR)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
