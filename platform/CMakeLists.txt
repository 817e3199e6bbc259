# signloc::platform — Linux adapters (clocks, files, cameras, encoders, logs). May use the OS,
# exceptions in third-party code it wraps, and the heap at initialisation; it hands core only
# views and fixed buffers. Each device backend is optional and chosen at build or start time.
# src/libcamera/ and src/config/ are separate libraries (below): the device library stays
# linkable statically (tests/vm) without libcamera's or yaml-cpp's shared-only builds.
file(GLOB_RECURSE SIGNLOC_PLATFORM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER SIGNLOC_PLATFORM_SOURCES EXCLUDE REGEX "/src/(libcamera|config)/")
add_library(signloc_platform STATIC ${SIGNLOC_PLATFORM_SOURCES})
add_library(signloc::platform ALIAS signloc_platform)
target_include_directories(signloc_platform PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(signloc_platform PUBLIC signloc_core PRIVATE signloc_warnings)
find_package(Threads REQUIRED)
target_link_libraries(signloc_platform PUBLIC Threads::Threads)

# Encoders: libgpiod 1.6 (v1 C API). Linked by name (-lgpiod), not by the .so path of the
# imported target, so the static VM probe (tests/vm) picks libgpiod.a with -static.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SIGNLOC_GPIOD REQUIRED libgpiod>=1.6)
target_include_directories(signloc_platform SYSTEM PUBLIC ${SIGNLOC_GPIOD_INCLUDE_DIRS})
target_link_directories(signloc_platform PUBLIC ${SIGNLOC_GPIOD_LIBRARY_DIRS})
target_link_libraries(signloc_platform PUBLIC ${SIGNLOC_GPIOD_LIBRARIES})

# libcamera backend (Debian's 0.0.3, C++17 API): signloc::platform_libcamera, with
# SIGNLOC_HAVE_LIBCAMERA=1 for its users. Its headers are included as system headers so that
# the project's -Werror warnings apply to our code only.
if(SIGNLOC_WITH_LIBCAMERA)
  pkg_check_modules(SIGNLOC_LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)
  file(GLOB SIGNLOC_LIBCAMERA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/libcamera/*.cpp)
  add_library(signloc_platform_libcamera STATIC ${SIGNLOC_LIBCAMERA_SOURCES})
  add_library(signloc::platform_libcamera ALIAS signloc_platform_libcamera)
  target_include_directories(signloc_platform_libcamera SYSTEM PRIVATE ${SIGNLOC_LIBCAMERA_INCLUDE_DIRS})
  target_link_libraries(signloc_platform_libcamera PUBLIC signloc_platform PkgConfig::SIGNLOC_LIBCAMERA
                        PRIVATE signloc_warnings)
  target_compile_definitions(signloc_platform_libcamera PUBLIC SIGNLOC_HAVE_LIBCAMERA=1)
endif()

# Onboard configuration parser (yaml-cpp): signloc::platform_config.
file(GLOB SIGNLOC_CONFIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/config/*.cpp)
add_library(signloc_platform_config STATIC ${SIGNLOC_CONFIG_SOURCES})
add_library(signloc::platform_config ALIAS signloc_platform_config)
target_link_libraries(signloc_platform_config PUBLIC signloc_platform PRIVATE signloc::yaml-cpp signloc_warnings)
# Image files (platform/src/image/): stb_image, compiled in one translation unit.
target_link_libraries(signloc_platform PRIVATE signloc::stb)
