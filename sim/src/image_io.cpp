#include <cstdio>
#include <cstring>

#include "signloc/sim/image.hpp"

// Static stb implementations: private to this translation unit, so another component defining
// its own stb implementation cannot clash at link time.
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdouble-promotion"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wpedantic"
#include <stb_image.h>
#include <stb_image_write.h>
#pragma GCC diagnostic pop

namespace signloc::sim {

bool loadGrayImage(const std::string& path, Gray8Image& out, std::string& error) {
  int w = 0, h = 0, n = 0;
  unsigned char* data = stbi_load(path.c_str(), &w, &h, &n, 0);
  if (data == nullptr) {
    const char* why = stbi_failure_reason();
    error = path + ": cannot read image (" + (why ? why : "unknown error") + ")";
    return false;
  }
  if (w <= 0 || h <= 0) {
    stbi_image_free(data);
    error = path + ": image is empty";
    return false;
  }
  out = Gray8Image(w, h);
  for (std::size_t i = 0; i < static_cast<std::size_t>(w) * h; ++i) {
    const unsigned char* p = data + i * static_cast<std::size_t>(n);
    if (n >= 3) {
      const int y = (299 * p[0] + 587 * p[1] + 114 * p[2] + 500) / 1000;
      out.pixels[i] = static_cast<std::uint8_t>(y > 255 ? 255 : y);
    } else {
      out.pixels[i] = p[0];
    }
  }
  stbi_image_free(data);
  return true;
}

namespace {
bool endsWith(const std::string& s, const char* suffix) {
  const std::size_t n = std::strlen(suffix);
  return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}
}  // namespace

bool writeGrayImage(const std::string& path, const Gray8Image& image, std::string& error) {
  if (image.width <= 0 || image.height <= 0) {
    error = path + ": refusing to write an empty image";
    return false;
  }
  if (endsWith(path, ".pgm")) {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr) {
      error = path + ": cannot open for writing";
      return false;
    }
    std::fprintf(f, "P5\n%d %d\n255\n", image.width, image.height);
    const std::size_t n = image.pixels.size();
    const bool ok = std::fwrite(image.pixels.data(), 1, n, f) == n;
    if (std::fclose(f) != 0 || !ok) {
      error = path + ": write failed";
      return false;
    }
    return true;
  }
  if (!stbi_write_png(path.c_str(), image.width, image.height, 1, image.pixels.data(),
                      image.width)) {
    error = path + ": cannot write PNG";
    return false;
  }
  return true;
}

bool writeRgbPng(const std::string& path, int width, int height,
                 const std::vector<std::uint8_t>& rgb, std::string& error) {
  if (width <= 0 || height <= 0 || rgb.size() != static_cast<std::size_t>(width) * height * 3) {
    error = path + ": bad RGB image size";
    return false;
  }
  if (!stbi_write_png(path.c_str(), width, height, 3, rgb.data(), width * 3)) {
    error = path + ": cannot write PNG";
    return false;
  }
  return true;
}

}  // namespace signloc::sim
