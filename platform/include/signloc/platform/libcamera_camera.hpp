// libcamera backend of the Camera interface (Debian's libcamera 0.0.3; build option
// SIGNLOC_WITH_LIBCAMERA, library target signloc::platform_libcamera). CameraConfig::device is
// a libcamera camera id ("" = the first camera). Gray from R8 (in place), YUYV, UYVY, NV12/NV21,
// YUV420, RGB888/BGR888. Timestamps: the buffer metadata timestamp (CLOCK_MONOTONIC, ns).
// libcamera allows one CameraManager per process: keep one LibcameraCamera open at a time.
#pragma once

#include <memory>

#include "signloc/platform/camera.hpp"

namespace signloc::platform {

std::unique_ptr<Camera> makeLibcameraCamera();

}  // namespace signloc::platform
