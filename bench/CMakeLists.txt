add_executable(vslcuts_bench_rays bench_rays.cpp)
target_compile_options(vslcuts_bench_rays PRIVATE -Wall -Wextra)
target_link_libraries(vslcuts_bench_rays PRIVATE vslcuts::vslcuts)
