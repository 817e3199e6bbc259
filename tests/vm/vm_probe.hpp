// Shared functions of the VM test probe (a static executable booted as the guest's test program).
#pragma once

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

namespace signloc::vmprobe {

class Checker {
 public:
  void expect(bool ok, const std::string& what) {
    std::printf("CHECK %s %s\n", ok ? "ok" : "FAIL", what.c_str());
    std::fflush(stdout);
    if (!ok) ++failures_;
  }
  int finish(const char* name) const {
    std::printf("%sTEST %s (%d failures)\n", name, failures_ == 0 ? "PASS" : "FAIL", failures_);
    std::fflush(stdout);
    return failures_ == 0 ? 0 : 1;
  }

 private:
  int failures_ = 0;
};

/// Writes `value` to a sysfs attribute (e.g. a driver's bind / unbind file).
inline bool writeSysfs(const std::string& path, const std::string& value) {
  const int fd = ::open(path.c_str(), O_WRONLY);
  if (fd < 0) return false;
  const bool ok = ::write(fd, value.data(), value.size()) == static_cast<ssize_t>(value.size());
  ::close(fd);
  return ok;
}

inline void printLatency(const char* name, std::vector<double> v) {
  if (v.empty()) return;
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) {
    return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
  };
  std::printf("FIGURE %s n=%zu min=%.2f median=%.2f p90=%.2f p99=%.2f max=%.2f\n", name, v.size(),
              v.front(), at(0.5), at(0.9), at(0.99), v.back());
  std::fflush(stdout);
}

/// Sets vivid's "Timestamp Source" control to start of exposure (false if not found).
bool setVividStartOfExposure(const std::string& dev);

int runCamera(int argc, char** argv);
int runPipeline(int argc, char** argv);
int runEncoders(int argc, char** argv);
int runUdevBridge(int argc, char** argv);

}  // namespace signloc::vmprobe
