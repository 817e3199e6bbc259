// Owned images for simulation and tools (outside core: std::vector storage), and file I/O via
// stb_image / stb_image_write.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "signloc/image.hpp"

namespace signloc::sim {

struct Gray8Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;  ///< row-major, stride = width

  Gray8Image() = default;
  Gray8Image(int w, int h, std::uint8_t fill = 0)
      : width(w), height(h), pixels(static_cast<std::size_t>(w) * h, fill) {}
  std::uint8_t& at(int u, int v) { return pixels[static_cast<std::size_t>(v) * width + u]; }
  std::uint8_t at(int u, int v) const { return pixels[static_cast<std::size_t>(v) * width + u]; }
  GrayView view() const { return GrayView(pixels.data(), width, height, width); }
  MutableGrayView mutableView() { return MutableGrayView(pixels.data(), width, height, width); }
};

struct GrayFImage {
  int width = 0;
  int height = 0;
  std::vector<float> pixels;
  GrayFImage() = default;
  GrayFImage(int w, int h, float fill = 0.0f)
      : width(w), height(h), pixels(static_cast<std::size_t>(w) * h, fill) {}
  float& at(int u, int v) { return pixels[static_cast<std::size_t>(v) * width + u]; }
  float at(int u, int v) const { return pixels[static_cast<std::size_t>(v) * width + u]; }
};

/// Loads PNG/JPEG/PGM/PPM/BMP (anything stb_image reads) as 8-bit gray (colour converted with
/// Rec.601 luma). On failure returns false and sets `error` to "<path>: <reason>".
bool loadGrayImage(const std::string& path, Gray8Image& out, std::string& error);
/// Writes PNG when the path ends in .png, binary PGM when it ends in .pgm. False + error on
/// failure.
bool writeGrayImage(const std::string& path, const Gray8Image& image, std::string& error);
/// Writes an RGB PNG (3 bytes per pixel, row-major) for debug overlays.
bool writeRgbPng(const std::string& path, int width, int height,
                 const std::vector<std::uint8_t>& rgb, std::string& error);

}  // namespace signloc::sim
