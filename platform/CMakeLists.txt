# signloc::platform — Linux adapters (clocks, files, cameras, encoders, logs). May use the OS,
# exceptions in third-party code it wraps, and the heap at initialisation; it hands core only
# views and fixed buffers. Each device backend is optional and chosen at build or start time.
#
# Two libraries, so that device code stays linkable statically (the VM probe in tests/vm):
#   signloc_platform_devices  clocks, V4L2, gpiod encoders, sensor threads (src/devices/ and the
#                             device sources listed below): needs only libc, libgpiod, threads.
#   signloc_platform          everything else (files: images, YAML parsers, recordings) and
#                             links the devices PUBLIC. Most code links only this one.
# src/libcamera/ and src/config/ are separate libraries (below).
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)

file(GLOB_RECURSE SIGNLOC_PLATFORM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER SIGNLOC_PLATFORM_SOURCES EXCLUDE REGEX "/src/(libcamera|config)/")
set(SIGNLOC_DEVICE_SOURCES ${SIGNLOC_PLATFORM_SOURCES})
list(FILTER SIGNLOC_DEVICE_SOURCES INCLUDE REGEX
     "/src/(devices/.*|clock|device_status|encoder_common|gpiod_encoder|null_camera|pixel_format|sensor_threads|v4l2_camera)\\.cpp$")
list(REMOVE_ITEM SIGNLOC_PLATFORM_SOURCES ${SIGNLOC_DEVICE_SOURCES})

add_library(signloc_platform_devices STATIC ${SIGNLOC_DEVICE_SOURCES})
add_library(signloc::platform_devices ALIAS signloc_platform_devices)
target_include_directories(signloc_platform_devices PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(signloc_platform_devices PUBLIC signloc_core Threads::Threads
                      PRIVATE signloc_warnings)

# Encoders: libgpiod 1.6 (v1 C API). Linked by name (-lgpiod), not by the .so path of the
# imported target, so the static VM probe (tests/vm) picks libgpiod.a with -static.
pkg_check_modules(SIGNLOC_GPIOD REQUIRED libgpiod>=1.6)
target_include_directories(signloc_platform_devices SYSTEM PUBLIC ${SIGNLOC_GPIOD_INCLUDE_DIRS})
target_link_directories(signloc_platform_devices PUBLIC ${SIGNLOC_GPIOD_LIBRARY_DIRS})
target_link_libraries(signloc_platform_devices PUBLIC ${SIGNLOC_GPIOD_LIBRARIES})

add_library(signloc_platform STATIC ${SIGNLOC_PLATFORM_SOURCES})
add_library(signloc::platform ALIAS signloc_platform)
target_include_directories(signloc_platform PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(signloc_platform PUBLIC signloc_platform_devices signloc_core
                      PRIVATE signloc_warnings)
# Image files (platform/src/image/): libjpeg-turbo for JPEG, stb_image (one translation unit)
# for PNG and PNM. Recording format (MCAP chunks compressed with zstd or lz4; src/recording/)
# and YAML files.
target_link_libraries(signloc_platform PRIVATE signloc::stb signloc::turbojpeg signloc::zstd
                      signloc::lz4 signloc::yaml-cpp)

# libcamera backend (Debian's 0.0.3, C++17 API): signloc::platform_libcamera, with
# SIGNLOC_HAVE_LIBCAMERA=1 for its users. Its headers are included as system headers so that
# the project's -Werror warnings apply to our code only.
if(SIGNLOC_WITH_LIBCAMERA)
  pkg_check_modules(SIGNLOC_LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)
  file(GLOB SIGNLOC_LIBCAMERA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/libcamera/*.cpp)
  list(FILTER SIGNLOC_LIBCAMERA_SOURCES EXCLUDE REGEX "_plugin\\.cpp$")
  add_library(signloc_platform_libcamera STATIC ${SIGNLOC_LIBCAMERA_SOURCES})
  add_library(signloc::platform_libcamera ALIAS signloc_platform_libcamera)
  target_include_directories(signloc_platform_libcamera SYSTEM PRIVATE ${SIGNLOC_LIBCAMERA_INCLUDE_DIRS})
  target_link_libraries(signloc_platform_libcamera PUBLIC signloc_platform PkgConfig::SIGNLOC_LIBCAMERA
                        PRIVATE signloc_warnings)
  target_compile_definitions(signloc_platform_libcamera PUBLIC SIGNLOC_HAVE_LIBCAMERA=1)
  # The same backend as a module, libsignloc_libcamera.so, that signlocd dlopen()s only when a
  # camera is configured with backend libcamera (loadLibcameraCamera): otherwise libcamera and
  # what it pulls in are never mapped. Exports only its two C entry points (the static
  # libraries' symbols stay hidden); built beside signlocd, installed in <libdir>/signloc.
  add_library(signloc_libcamera MODULE src/libcamera/libcamera_plugin.cpp)
  target_link_libraries(signloc_libcamera PRIVATE signloc_platform_libcamera signloc_warnings)
  set_target_properties(signloc_libcamera PROPERTIES PREFIX "lib" CXX_VISIBILITY_PRESET hidden
                        LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/firmware)
  target_link_options(signloc_libcamera PRIVATE -Wl,--exclude-libs,ALL)
  if(NOT SIGNLOC_SANITIZE AND NOT SIGNLOC_TSAN)
    target_link_options(signloc_libcamera PRIVATE -Wl,-z,defs)
  endif()
  install(TARGETS signloc_libcamera LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/signloc)
endif()
# The plugin loader (in signloc_platform, which does not link libcamera) finds the installed
# module relative to the executable.
set_source_files_properties(src/libcamera_plugin_loader.cpp PROPERTIES
                            COMPILE_DEFINITIONS SIGNLOC_INSTALL_LIBDIR="${CMAKE_INSTALL_LIBDIR}")
target_link_libraries(signloc_platform PUBLIC ${CMAKE_DL_LIBS})

# Onboard configuration parser (yaml-cpp): signloc::platform_config.
file(GLOB SIGNLOC_CONFIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/config/*.cpp)
add_library(signloc_platform_config STATIC ${SIGNLOC_CONFIG_SOURCES})
add_library(signloc::platform_config ALIAS signloc_platform_config)
target_link_libraries(signloc_platform_config PUBLIC signloc_platform PRIVATE signloc::yaml-cpp signloc_warnings)

# Frame sizes and call graphs of the code on the sensor threads, for the stack_budget test
# (signloc_stack_usage in cmake/SignlocFlags.cmake).
foreach(_target signloc_platform_devices signloc_platform signloc_platform_libcamera)
  if(TARGET ${_target})
    signloc_record_stack_usage(${_target})
  endif()
endforeach()
