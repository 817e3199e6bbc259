// Camera pixel formats the platform layer understands, and their conversion to the 8-bit gray
// image the core consumes (luma only: Y of YUV formats, BT.601 weights for RGB).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "signloc/image.hpp"

namespace signloc::platform {

enum class PixelFormat : std::uint8_t {
  kAuto = 0,  ///< pick the best the device offers (GREY first: no conversion)
  kGrey,      ///< 8-bit luma (V4L2 GREY, libcamera R8)
  kYuyv,      ///< packed 4:2:2 Y0 U Y1 V
  kUyvy,      ///< packed 4:2:2 U Y0 V Y1
  kNv12,      ///< planar Y then interleaved UV (also NV21: same luma plane)
  kYuv420,    ///< planar Y, U, V (YU12 / YV12: same luma plane)
  kRgb24,     ///< packed R G B
  kBgr24,     ///< packed B G R
};

/// "GREY", "YUYV", ... ("auto" for kAuto).
const char* toString(PixelFormat format) noexcept;
/// Parses the names above (case-insensitive). False if unknown.
bool parsePixelFormat(const std::string& name, PixelFormat& out) noexcept;

/// Converts one frame to gray. `src` holds `src_bytes` bytes; rows are `bytes_per_line` apart
/// (for planar formats: of the luma plane). `dst` must be width x height. Returns false (and
/// writes nothing) when the buffer is too small for the format and size, or the format is kAuto.
bool convertToGray(PixelFormat format, const std::uint8_t* src, std::size_t src_bytes,
                   std::size_t bytes_per_line, MutableGrayView dst) noexcept;

/// True for the formats whose first plane is the 8-bit luma image itself (GREY, NV12/NV21,
/// YU12/YV12): a gray frame is a view of the capture buffer, no conversion or copy.
bool hasLumaPlane(PixelFormat format) noexcept;

/// Gray view of a frame of such a format without a copy: `out` views `src` with rows
/// `bytes_per_line` apart (the stride may exceed the width). Returns false (and leaves `out`
/// alone) for a packed format, a stride below the width, or a buffer too small for the size.
bool lumaView(PixelFormat format, const std::uint8_t* src, std::size_t src_bytes,
              std::size_t bytes_per_line, int width, int height, GrayView& out) noexcept;

/// Minimal bytes per line for a format and width (luma plane for planar formats).
std::size_t minBytesPerLine(PixelFormat format, int width) noexcept;

}  // namespace signloc::platform
