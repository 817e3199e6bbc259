// A per-process path in GoogleTest's temporary directory, so that test binaries running in
// parallel (ctest -j, one process per test) never share a file:
//   <TempDir>signloc_<area>_<pid>_<name>
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <string>

namespace signloc::test {

inline std::string tempPath(const std::string& area, const std::string& name) {
  return ::testing::TempDir() + "signloc_" + area + "_" + std::to_string(::getpid()) + "_" + name;
}

}  // namespace signloc::test
