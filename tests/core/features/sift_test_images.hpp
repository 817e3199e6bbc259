// Synthetic test images for the SIFT tests (test-only; may allocate).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "signloc/image.hpp"

namespace signloc::test {

struct TestImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;
  GrayView view() const { return GrayView(pixels.data(), width, height); }
};

/// Integer-only scene (discs, rectangles, grey levels from an LCG, then two 3x3 box blurs):
/// bit-identical on every target, for the cross-architecture golden test.
inline TestImage integerScene(int width, int height, std::uint32_t seed) {
  TestImage img{width, height, std::vector<std::uint8_t>(static_cast<std::size_t>(width) * height)};
  std::vector<int> acc(img.pixels.size(), 90);
  std::uint32_t state = seed;
  const auto next = [&state]() {
    state = state * 1664525u + 1013904223u;
    return state >> 8;
  };
  for (int k = 0; k < 140; ++k) {
    const int cx = static_cast<int>(next() % static_cast<std::uint32_t>(width));
    const int cy = static_cast<int>(next() % static_cast<std::uint32_t>(height));
    const int r = 2 + static_cast<int>(next() % 22u);
    const int level = static_cast<int>(next() % 256u);
    const bool disc = (next() & 1u) != 0;
    const int rh = disc ? r : 1 + static_cast<int>(next() % 30u);
    for (int y = std::max(0, cy - rh); y < std::min(height, cy + rh + 1); ++y)
      for (int x = std::max(0, cx - r); x < std::min(width, cx + r + 1); ++x) {
        const int dx = x - cx;
        const int dy = y - cy;
        if (!disc || dx * dx + dy * dy <= r * r)
          acc[static_cast<std::size_t>(y) * width + x] = level;
      }
  }
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<int> tmp(acc.size());
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        int sum = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int yy = std::clamp(y + dy, 0, height - 1);
            const int xx = std::clamp(x + dx, 0, width - 1);
            sum += acc[static_cast<std::size_t>(yy) * width + xx];
          }
        tmp[static_cast<std::size_t>(y) * width + x] = (sum + 4) / 9;
      }
    acc.swap(tmp);
  }
  for (std::size_t i = 0; i < acc.size(); ++i)
    img.pixels[i] = static_cast<std::uint8_t>(std::clamp(acc[i], 0, 255));
  return img;
}

/// Renders f(u, v) (intensity 0..255, clamped and rounded) into a new image.
template <typename F>
TestImage render(int width, int height, F&& f) {
  TestImage img{width, height, std::vector<std::uint8_t>(static_cast<std::size_t>(width) * height)};
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      const double value = f(static_cast<double>(u), static_cast<double>(v));
      img.pixels[static_cast<std::size_t>(v) * width + u] =
          static_cast<std::uint8_t>(std::clamp(std::lround(value), 0L, 255L));
    }
  return img;
}

inline double gaussBlob(double u, double v, double cu, double cv, double sigma) {
  const double du = u - cu;
  const double dv = v - cv;
  return std::exp(-(du * du + dv * dv) / (2.0 * sigma * sigma));
}

}  // namespace signloc::test
