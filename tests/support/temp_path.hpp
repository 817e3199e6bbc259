// Per-process paths in GoogleTest's temporary directory, so that test binaries running in
// parallel (ctest -j, one process per test) never share a file:
//   tempPath: <TempDir>signloc_<area>_<pid>_<name>
//   TempDir:  a fresh directory <TempDir>signloc_<area>_XXXXXX (mkdtemp), removed with its
//             contents when the object goes (only a directory it made).
#pragma once

#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

namespace signloc::test {

inline std::string tempPath(const std::string& area, const std::string& name) {
  return ::testing::TempDir() + "signloc_" + area + "_" + std::to_string(::getpid()) + "_" + name;
}

class TempDir {
 public:
  explicit TempDir(const std::string& area) {
    std::string tmpl = ::testing::TempDir() + "signloc_" + area + "_XXXXXX";
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    const char* made = mkdtemp(buf.data());
    EXPECT_NE(made, nullptr) << tmpl;
    owned_ = made != nullptr;
    path_ = owned_ ? std::string(made) : ::testing::TempDir();
  }
  ~TempDir() {
    std::error_code ec;
    if (owned_) std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  bool owned_ = false;
};

}  // namespace signloc::test
