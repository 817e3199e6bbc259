# Third-party libraries of platform/, sim/ and firmware/, as imported targets that work on the
# host and in the multiarch cross builds alike:
#   signloc::yaml-cpp  signloc::zstd  signloc::lz4  signloc::stb (header-only, stb_image & co.)
# Core uses none of them.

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
    target_link_libraries(signloc::yaml-cpp INTERFACE yaml-cpp)
  endif()
endif()

find_package(PkgConfig REQUIRED)
if(NOT TARGET signloc::zstd)
  pkg_check_modules(SIGNLOC_ZSTD REQUIRED IMPORTED_TARGET libzstd)
  add_library(signloc::zstd ALIAS PkgConfig::SIGNLOC_ZSTD)
  pkg_check_modules(SIGNLOC_LZ4 REQUIRED IMPORTED_TARGET liblz4)
  add_library(signloc::lz4 ALIAS PkgConfig::SIGNLOC_LZ4)
endif()

if(NOT TARGET signloc::stb)
  find_path(SIGNLOC_STB_INCLUDE stb_image.h PATH_SUFFIXES stb REQUIRED)
  add_library(signloc::stb INTERFACE IMPORTED)
  target_include_directories(signloc::stb INTERFACE ${SIGNLOC_STB_INCLUDE})
endif()
