#include "signloc/platform/pixel_format.hpp"

#include <strings.h>

namespace signloc::platform {

namespace {
struct Name {
  PixelFormat format;
  const char* name;
};
constexpr Name kNames[] = {
    {PixelFormat::kAuto, "auto"},  {PixelFormat::kGrey, "GREY"},  {PixelFormat::kYuyv, "YUYV"},
    {PixelFormat::kUyvy, "UYVY"},  {PixelFormat::kNv12, "NV12"},  {PixelFormat::kYuv420, "YU12"},
    {PixelFormat::kRgb24, "RGB3"}, {PixelFormat::kBgr24, "BGR3"},
};
}  // namespace

const char* toString(PixelFormat format) noexcept {
  for (const Name& n : kNames)
    if (n.format == format) return n.name;
  return "?";
}

bool parsePixelFormat(const std::string& name, PixelFormat& out) noexcept {
  for (const Name& n : kNames) {
    if (strcasecmp(n.name, name.c_str()) == 0) {
      out = n.format;
      return true;
    }
  }
  if (strcasecmp(name.c_str(), "GRAY") == 0 || strcasecmp(name.c_str(), "R8") == 0) {
    out = PixelFormat::kGrey;
    return true;
  }
  if (strcasecmp(name.c_str(), "RGB24") == 0) return (out = PixelFormat::kRgb24), true;
  if (strcasecmp(name.c_str(), "BGR24") == 0) return (out = PixelFormat::kBgr24), true;
  if (strcasecmp(name.c_str(), "YUV420") == 0) return (out = PixelFormat::kYuv420), true;
  return false;
}

std::size_t minBytesPerLine(PixelFormat format, int width) noexcept {
  const auto w = static_cast<std::size_t>(width < 0 ? 0 : width);
  switch (format) {
    case PixelFormat::kGrey:
    case PixelFormat::kNv12:
    case PixelFormat::kYuv420:
      return w;
    case PixelFormat::kYuyv:
    case PixelFormat::kUyvy:
      return 2 * w;
    case PixelFormat::kRgb24:
    case PixelFormat::kBgr24:
      return 3 * w;
    case PixelFormat::kAuto:
      break;
  }
  return 0;
}

bool hasLumaPlane(PixelFormat format) noexcept {
  return format == PixelFormat::kGrey || format == PixelFormat::kNv12 ||
         format == PixelFormat::kYuv420;
}

bool lumaView(PixelFormat format, const std::uint8_t* src, std::size_t src_bytes,
              std::size_t bytes_per_line, int width, int height, GrayView& out) noexcept {
  if (src == nullptr || !hasLumaPlane(format) || width <= 0 || height <= 0) return false;
  const auto w = static_cast<std::size_t>(width);
  if (bytes_per_line < w) return false;
  if (src_bytes < bytes_per_line * static_cast<std::size_t>(height - 1) + w) return false;
  out = GrayView(src, width, height, static_cast<std::ptrdiff_t>(bytes_per_line));
  return true;
}

bool convertToGray(PixelFormat format, const std::uint8_t* src, std::size_t src_bytes,
                   std::size_t bytes_per_line, MutableGrayView dst) noexcept {
  if (src == nullptr || dst.empty() || format == PixelFormat::kAuto) return false;
  const std::size_t min_bpl = minBytesPerLine(format, dst.width);
  if (bytes_per_line < min_bpl) return false;
  // Only the luma plane is read: the last row needs min_bpl bytes, not a full stride.
  const std::size_t needed = bytes_per_line * static_cast<std::size_t>(dst.height - 1) + min_bpl;
  if (src_bytes < needed) return false;
  for (int v = 0; v < dst.height; ++v) {
    const std::uint8_t* in = src + bytes_per_line * static_cast<std::size_t>(v);
    std::uint8_t* out = dst.row(v);
    switch (format) {
      case PixelFormat::kGrey:
      case PixelFormat::kNv12:
      case PixelFormat::kYuv420:
        for (int u = 0; u < dst.width; ++u) out[u] = in[u];
        break;
      case PixelFormat::kYuyv:
        for (int u = 0; u < dst.width; ++u) out[u] = in[2 * u];
        break;
      case PixelFormat::kUyvy:
        for (int u = 0; u < dst.width; ++u) out[u] = in[2 * u + 1];
        break;
      case PixelFormat::kRgb24:
      case PixelFormat::kBgr24: {
        // BT.601 luma in 8.8 fixed point: Y = (77 R + 150 G + 29 B + 128) >> 8.
        const int r_off = format == PixelFormat::kRgb24 ? 0 : 2;
        const int b_off = 2 - r_off;
        for (int u = 0; u < dst.width; ++u) {
          const std::uint8_t* p = in + 3 * u;
          out[u] =
              static_cast<std::uint8_t>((77 * p[r_off] + 150 * p[1] + 29 * p[b_off] + 128) >> 8);
        }
        break;
      }
      case PixelFormat::kAuto:
        return false;
    }
  }
  return true;
}

}  // namespace signloc::platform
