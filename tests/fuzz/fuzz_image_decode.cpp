// Image files (PNG, JPEG, PGM/PPM) through decodeGrayImage, with the build's size limits, and
// once more with a small limit so that the header-only size refusal is exercised too.
#include <cstddef>
#include <cstdint>

#include "signloc/platform/image_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  signloc::platform::GrayImage image;
  std::string error;
  if (signloc::platform::decodeGrayImage(data, size, "fuzz", image, error)) {
    if (image.width <= 0 || image.height <= 0 ||
        image.pixels.size() != static_cast<std::size_t>(image.width) * image.height)
      __builtin_trap();
  } else if (error.empty()) {
    __builtin_trap();  // a refusal always says why
  }
  signloc::platform::GrayImage small;
  (void)signloc::platform::decodeGrayImage(data, size, "fuzz", small, error, 32, 32);
  return 0;
}
