// Camera frame conversion to gray (V4L2 and libcamera buffers): every supported format with
// any width, height, bytes-per-line and buffer size the input picks, including wrong ones. The
// destination is exactly width x height (ASan catches any write past it); a conversion that
// fails must not have written anything.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "signloc/platform/pixel_format.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 6) return 0;
  using signloc::platform::PixelFormat;
  const auto format = static_cast<PixelFormat>(data[0] % 8);
  const int width = 1 + (data[1] | ((data[2] & 1) << 8));   // 1..512
  const int height = 1 + (data[3] | ((data[2] & 2) << 7));  // 1..512
  // Bytes per line: the minimum plus a little, or anything (often too small).
  const std::size_t min_bpl = signloc::platform::minBytesPerLine(format, width);
  const std::size_t bpl = (data[4] & 0x80) ? min_bpl + (data[4] & 0x7f) : data[4] * 4u + data[5];
  data += 6;
  size -= 6;
  std::vector<std::uint8_t> src(data, data + size);  // exact size: reads past it are caught
  std::vector<std::uint8_t> dst(static_cast<std::size_t>(width) * height, 0xA5);
  signloc::MutableGrayView view(dst.data(), width, height, width);
  if (!signloc::platform::convertToGray(format, src.data(), src.size(), bpl, view)) {
    for (std::uint8_t v : dst)
      if (v != 0xA5) __builtin_trap();
  }
  return 0;
}
