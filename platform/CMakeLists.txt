# signloc::platform — Linux adapters (clocks, files, cameras, encoders, logs). May use the OS,
# exceptions in third-party code it wraps, and the heap at initialisation; it hands core only
# views and fixed buffers. Each device backend is optional and chosen at build or start time.
file(GLOB_RECURSE SIGNLOC_PLATFORM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(signloc_platform STATIC ${SIGNLOC_PLATFORM_SOURCES})
add_library(signloc::platform ALIAS signloc_platform)
target_include_directories(signloc_platform PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(signloc_platform PUBLIC signloc_core PRIVATE signloc_warnings)
find_package(Threads REQUIRED)
target_link_libraries(signloc_platform PUBLIC Threads::Threads)
# Calibration files (ROS camera_info, OpenCV FileStorage YAML) are parsed with yaml-cpp.
target_link_libraries(signloc_platform PRIVATE signloc::yaml-cpp)
