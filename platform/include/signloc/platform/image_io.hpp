// Image files -> 8-bit gray images for core (PGM/PPM and PNG decoded with stb_image, JPEG with
// libjpeg-turbo, which checks corrupt entropy-coded data that stb_image does not).
//
// Colour PNG/PPM is converted to gray with the ITU-R BT.601 luma weights Y = 0.299 R + 0.587 G +
// 0.114 B in 14-bit fixed point, rounded (the same weights and rounding as OpenCV's cvtColor
// RGB2GRAY, so comparisons against OpenCV see the same input); a colour JPEG gives the luma it
// stores (the same weights; what OpenCV's grayscale imread reads). An alpha channel is ignored;
// 16-bit files are reduced to 8 bits by stb_image.
//
// Errors are values: every message names the file and the problem (missing, unreadable, empty,
// not an image, corrupt or truncated, zero-size, larger than the allowed size). The size check
// uses the header only, so a huge file is refused before it is decoded.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "signloc/image.hpp"
#include "signloc/limits.hpp"

namespace signloc::platform {

/// A decoded gray image (owning; allocated once per load, outside the real-time path).
struct GrayImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;  ///< row-major, stride == width

  GrayView view() const noexcept { return GrayView(pixels.data(), width, height, width); }
};

/// Largest accepted file, bytes (far above any 640x480 image; refuses accidental huge inputs).
inline constexpr std::size_t kMaxImageFileBytes = std::size_t{64} << 20;

/// Loads `path` as gray. Images wider than `max_width` or taller than `max_height` are refused
/// (default: the core's build limits). Returns true on success; otherwise `error` holds
/// "<path>: <problem>" and `out` is left empty.
[[nodiscard]] bool loadGrayImage(const std::string& path, GrayImage& out, std::string& error,
                                 int max_width = limits::kMaxImageWidth,
                                 int max_height = limits::kMaxImageHeight);

/// Same from bytes already in memory; `name` is used in messages.
[[nodiscard]] bool decodeGrayImage(const std::uint8_t* bytes, std::size_t size,
                                   const std::string& name, GrayImage& out, std::string& error,
                                   int max_width = limits::kMaxImageWidth,
                                   int max_height = limits::kMaxImageHeight);

/// BT.601 luma of one pixel (see above): (4899 R + 9617 G + 1868 B + 8192) >> 14.
inline std::uint8_t rgbToGray(std::uint8_t r, std::uint8_t g, std::uint8_t b) noexcept {
  return static_cast<std::uint8_t>((4899u * r + 9617u * g + 1868u * b + 8192u) >> 14);
}

/// Writes a binary PGM (P5) file; returns false and sets `error` (naming the file) on failure.
[[nodiscard]] bool writePgm(const std::string& path, const GrayView& image, std::string& error);

}  // namespace signloc::platform
