# A C++ program that uses an installed vslcuts through find_package (tests/consumer/check.sh
# installs the build into a prefix, builds this against it and runs it: ctest Install.Consumer).
cmake_minimum_required(VERSION 3.18)
project(vslcuts_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(vslcuts 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE vslcuts::vslcuts)
