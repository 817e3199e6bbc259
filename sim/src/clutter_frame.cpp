#include "signloc/sim/clutter_frame.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace signloc::sim {

namespace {

// Reflectance of a sign-like figure of outer radius r at (x, y) from its centre (pixels), or
// < 0 outside it. kind 0: E in a ring, 1: E without a ring, 2: ring without an E.
float figureGray(int kind, double r, double x, double y) {
  const double d = std::hypot(x, y);
  if (d > r) return -1.0f;
  if (kind != 1 && d > 0.8 * r) return 70.0f;  // the ring (a red's luma)
  // Block E centred on the disc: height h, width 0.7 h, stroke h / 5, spine on the left.
  const double h = 0.9 * r, wid = 0.7 * h, st = h / 5.0;
  const double ex = x + 0.5 * wid, ey = y + 0.5 * h;
  if (kind != 2 && ex >= 0.0 && ex <= wid && ey >= 0.0 && ey <= h) {
    const bool spine = ex <= st;
    const bool arm = ey <= st || (ey >= 0.5 * (h - st) && ey <= 0.5 * (h + st)) || ey >= h - st;
    if (spine || arm) return 20.0f;
  }
  return 235.0f;
}

}  // namespace

Gray8Image clutterFrame(const ClutterFrameParams& p) {
  std::mt19937_64 rng(p.seed);
  Gray8Image img(p.width, p.height, 128);
  // Blocky texture: 4 x 4 px cells of random grey.
  std::uniform_int_distribution<int> cell_grey(70, 190);
  const int cw = (p.width + 3) / 4;
  std::vector<std::uint8_t> cells(static_cast<std::size_t>(cw) * ((p.height + 3) / 4));
  for (auto& c : cells) c = static_cast<std::uint8_t>(cell_grey(rng));
  for (int v = 0; v < p.height; ++v)
    for (int u = 0; u < p.width; ++u)
      img.at(u, v) = cells[static_cast<std::size_t>(v / 4) * cw + u / 4];
  // Dots on a jittered grid (random ones would merge into fewer, larger blobs).
  std::uniform_real_distribution<double> jitter(-1.0, 1.0), pr(2.0, 3.5);
  std::bernoulli_distribution dark(0.5);
  const int sp = p.dot_spacing_px;
  for (int gv = sp / 2; gv < p.height; gv += sp)
    for (int gu = sp / 2; gu < p.width; gu += sp) {
      const double cu = gu + jitter(rng), cv = gv + jitter(rng), r = pr(rng);
      const std::uint8_t g = dark(rng) ? 15 : 245;
      for (int v = std::max(0, static_cast<int>(cv - r)); v <= std::min(p.height - 1, static_cast<int>(cv + r)); ++v)
        for (int u = std::max(0, static_cast<int>(cu - r)); u <= std::min(p.width - 1, static_cast<int>(cu + r)); ++u)
          if ((u - cu) * (u - cu) + (v - cv) * (v - cv) <= r * r) img.at(u, v) = g;
    }
  // Figures, one per grid cell, radius 8 .. 0.45 x the cell.
  const double cell_w = static_cast<double>(p.width) / p.grid_columns;
  const double cell_h = static_cast<double>(p.height) / p.grid_rows;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int row = 0; row < p.grid_rows; ++row)
    for (int col = 0; col < p.grid_columns; ++col) {
      const int kind = (row * p.grid_columns + col) % 5 == 4 ? 1 + static_cast<int>(unit(rng) * 2.0) % 2 : 0;
      const double r = 8.0 + unit(rng) * (0.45 * std::min(cell_w, cell_h) - 8.0);
      const double cu = (col + 0.5) * cell_w, cv = (row + 0.5) * cell_h;
      for (int v = static_cast<int>(cv - r) - 1; v <= static_cast<int>(cv + r) + 1; ++v)
        for (int u = static_cast<int>(cu - r) - 1; u <= static_cast<int>(cu + r) + 1; ++u) {
          if (u < 0 || v < 0 || u >= p.width || v >= p.height) continue;
          double sum = 0.0;
          int inside = 0;
          for (int a = 0; a < 2; ++a)
            for (int b = 0; b < 2; ++b) {
              const float g = figureGray(kind, r, u + 0.25 + 0.5 * b - cu, v + 0.25 + 0.5 * a - cv);
              if (g >= 0.0f) {
                sum += static_cast<double>(g);
                ++inside;
              }
            }
          if (inside == 0) continue;
          const double bg = img.at(u, v);
          img.at(u, v) = static_cast<std::uint8_t>(std::lround((sum + (4 - inside) * bg) / 4.0));
        }
    }
  return img;
}

}  // namespace signloc::sim
