#include "signloc/platform/device_status.hpp"

#include <cstring>

namespace signloc::platform {

DeviceStatus DeviceStatus::fromErrno(int err, const std::string& what) {
  if (err <= 0) err = EIO;  // defensive: an errno of 0 must still be an error
  return DeviceStatus{-err, what + ": " + std::strerror(err) + " (" + std::to_string(-err) + ")"};
}

DeviceStatus DeviceStatus::error(int err, std::string message) {
  if (err <= 0) err = EIO;
  return DeviceStatus{-err, std::move(message)};
}

}  // namespace signloc::platform
