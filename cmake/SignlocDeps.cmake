# Third-party libraries of platform/, sim/ and firmware/, as imported targets that work on the
# host and in the multiarch cross builds alike:
#   signloc::yaml-cpp  signloc::zstd  signloc::lz4  signloc::stb (header-only, stb_image & co.)
#   signloc::turbojpeg (libjpeg-turbo's TurboJPEG API: JPEG decoding)
# Core uses none of them.
#
# SIGNLOC_STATIC_THIRD_PARTY (host builds without sanitizers): their static archives instead of the
# shared libraries, and `signloc` links statically, libc included (firmware/CMakeLists.txt).
# A shared library is resident as a whole, in practice: libstdc++.so alone is ~1.5 MB of the
# tool's peak memory (issue #4: `signloc features` <= 8 MiB); static linking maps only what is
# used. No shared library may then pull libstdc++.so in again, hence yaml-cpp static too.
if(SIGNLOC_SANITIZE OR CMAKE_CROSSCOMPILING OR NOT CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(SIGNLOC_STATIC_THIRD_PARTY OFF)
endif()

# yaml-cpp: libyaml-cpp-dev is not co-installable across architectures, so cross builds use the
# host's (architecture-independent) headers with the target's runtime library, by soname.
if(NOT TARGET signloc::yaml-cpp)
  add_library(signloc::yaml-cpp INTERFACE IMPORTED)
  if(CMAKE_CROSSCOMPILING)
    find_library(SIGNLOC_YAML_CPP_LIBRARY NAMES libyaml-cpp.so.0.7 yaml-cpp REQUIRED)
    find_path(SIGNLOC_YAML_CPP_INCLUDE yaml-cpp/yaml.h PATHS /usr/include NO_CMAKE_FIND_ROOT_PATH REQUIRED)
    target_link_libraries(signloc::yaml-cpp INTERFACE ${SIGNLOC_YAML_CPP_LIBRARY})
    target_include_directories(signloc::yaml-cpp INTERFACE ${SIGNLOC_YAML_CPP_INCLUDE})
  else()
    find_package(yaml-cpp 0.7 REQUIRED)
    find_library(SIGNLOC_YAML_CPP_ARCHIVE NAMES libyaml-cpp.a)
    if(SIGNLOC_STATIC_THIRD_PARTY AND SIGNLOC_YAML_CPP_ARCHIVE)
      get_target_property(_yaml_inc yaml-cpp INTERFACE_INCLUDE_DIRECTORIES)
      target_link_libraries(signloc::yaml-cpp INTERFACE ${SIGNLOC_YAML_CPP_ARCHIVE})
      target_include_directories(signloc::yaml-cpp INTERFACE ${_yaml_inc})
    else()
      target_link_libraries(signloc::yaml-cpp INTERFACE yaml-cpp)
    endif()
  endif()
endif()

find_package(PkgConfig REQUIRED)
if(NOT TARGET signloc::zstd)
  pkg_check_modules(SIGNLOC_ZSTD REQUIRED IMPORTED_TARGET libzstd)
  pkg_check_modules(SIGNLOC_LZ4 REQUIRED IMPORTED_TARGET liblz4)
  find_library(SIGNLOC_ZSTD_ARCHIVE NAMES libzstd.a HINTS ${SIGNLOC_ZSTD_LIBRARY_DIRS})
  find_library(SIGNLOC_LZ4_ARCHIVE NAMES liblz4.a HINTS ${SIGNLOC_LZ4_LIBRARY_DIRS})
  if(SIGNLOC_STATIC_THIRD_PARTY AND SIGNLOC_ZSTD_ARCHIVE AND SIGNLOC_LZ4_ARCHIVE)
    add_library(signloc::zstd INTERFACE IMPORTED)
    target_link_libraries(signloc::zstd INTERFACE ${SIGNLOC_ZSTD_ARCHIVE})
    target_include_directories(signloc::zstd INTERFACE ${SIGNLOC_ZSTD_INCLUDE_DIRS})
    add_library(signloc::lz4 INTERFACE IMPORTED)
    target_link_libraries(signloc::lz4 INTERFACE ${SIGNLOC_LZ4_ARCHIVE})
    target_include_directories(signloc::lz4 INTERFACE ${SIGNLOC_LZ4_INCLUDE_DIRS})
  else()
    add_library(signloc::zstd ALIAS PkgConfig::SIGNLOC_ZSTD)
    add_library(signloc::lz4 ALIAS PkgConfig::SIGNLOC_LZ4)
  endif()
endif()

if(NOT TARGET signloc::turbojpeg)
  pkg_check_modules(SIGNLOC_TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
  find_library(SIGNLOC_TURBOJPEG_ARCHIVE NAMES libturbojpeg.a HINTS ${SIGNLOC_TURBOJPEG_LIBRARY_DIRS})
  if(SIGNLOC_STATIC_THIRD_PARTY AND SIGNLOC_TURBOJPEG_ARCHIVE)
    add_library(signloc::turbojpeg INTERFACE IMPORTED)
    target_link_libraries(signloc::turbojpeg INTERFACE ${SIGNLOC_TURBOJPEG_ARCHIVE})
    target_include_directories(signloc::turbojpeg INTERFACE ${SIGNLOC_TURBOJPEG_INCLUDE_DIRS})
  else()
    add_library(signloc::turbojpeg ALIAS PkgConfig::SIGNLOC_TURBOJPEG)
  endif()
endif()

if(NOT TARGET signloc::stb)
  find_path(SIGNLOC_STB_INCLUDE stb_image.h PATH_SUFFIXES stb REQUIRED)
  add_library(signloc::stb INTERFACE IMPORTED)
  target_include_directories(signloc::stb INTERFACE ${SIGNLOC_STB_INCLUDE})
endif()
