// Error reporting of the platform layer: `-errno`-style codes with a message that names the
// device or file and the failed step ("/dev/video0: VIDIOC_S_FMT: Invalid argument (-22)").
#pragma once

#include <string>

namespace signloc::platform {

struct DeviceStatus {
  int code = 0;         ///< 0 on success, otherwise a negative errno value (-ENODEV, -ETIMEDOUT...)
  std::string message;  ///< empty on success

  bool ok() const noexcept { return code == 0; }
  explicit operator bool() const noexcept { return ok(); }

  static DeviceStatus success() { return DeviceStatus{}; }
  /// code = -err; message = "<what>: <strerror(err)> (-err)".
  static DeviceStatus fromErrno(int err, const std::string& what);
  /// code = -err with a message given verbatim.
  static DeviceStatus error(int err, std::string message);
};

}  // namespace signloc::platform
