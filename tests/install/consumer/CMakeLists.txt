# A downstream project: finds the installed signloc package and links signloc::core.
cmake_minimum_required(VERSION 3.25)
project(signloc_consumer CXX)
find_package(signloc REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE signloc::core)
