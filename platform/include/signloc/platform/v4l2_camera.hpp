// V4L2 capture backend (see camera.hpp for the contract). The device must offer
// V4L2_CAP_VIDEO_CAPTURE + V4L2_CAP_STREAMING; formats: GREY (used in place, no copy), YUYV,
// UYVY, NV12/NV21, YU12/YV12, RGB3, BGR3 (converted to gray).
#pragma once

#include <cstdint>

#include "signloc/platform/camera.hpp"

namespace signloc::platform {

/// V4L2 fourcc of a PixelFormat (0 for kAuto), and back (kAuto when not supported).
std::uint32_t toV4l2Fourcc(PixelFormat format) noexcept;
PixelFormat fromV4l2Fourcc(std::uint32_t fourcc) noexcept;

/// Microseconds timeval of a V4L2 buffer to nanoseconds.
inline std::int64_t v4l2TimestampNs(std::int64_t tv_sec, std::int64_t tv_usec) noexcept {
  return tv_sec * 1000000000LL + tv_usec * 1000LL;
}

}  // namespace signloc::platform
