#include "signloc/detector/blob.hpp"

#include <algorithm>
#include <cmath>

namespace signloc {

namespace {
/// The square ROI of half-size roi_half_px (at least 2, at most the fill's kMaxBlobRoiSide)
/// around (cu, cv), clipped to the image; bounds inclusive.
struct RoiBounds {
  int u0, v0, u1, v1;
};
RoiBounds clipRoi(const GrayView& image, int cu, int cv, int roi_half_px) noexcept {
  if (roi_half_px < 2) roi_half_px = 2;
  if (2 * roi_half_px + 1 > limits::kMaxBlobRoiSide) roi_half_px = (limits::kMaxBlobRoiSide - 1) / 2;
  return RoiBounds{std::max(0, cu - roi_half_px), std::max(0, cv - roi_half_px),
                   std::min(image.width - 1, cu + roi_half_px),
                   std::min(image.height - 1, cv + roi_half_px)};
}
}  // namespace

float localWhiteLevel(const GrayView& image, int u, int v, float g_l, int max_r) noexcept {
  constexpr float kRise = 24.0f, kMinFall = 12.0f;
  // The two smallest ray maxima: the second is the result (one ray may cross a corner of the E
  // and fall back into ink after an anti-aliased pixel).
  float white = 256.0f, lowest = 256.0f;
  if (!image.contains(u, v)) return white;
  for (int d = 0; d < 8; ++d) {
    static constexpr int kDu[8] = {1, 1, 0, -1, -1, -1, 0, 1};
    static constexpr int kDv[8] = {0, 1, 1, 1, 0, -1, -1, -1};
    float m = g_l;
    bool risen = false;
    int bright = 0;  // pixels within `fall` of the running maximum
    for (int t = 1; t <= max_r; ++t) {
      const int x = u + t * kDu[d], y = v + t * kDv[d];
      if (!image.contains(x, y)) break;
      const float g = static_cast<float>(image.at(x, y));
      const float fall = 0.25f * (m - g_l) > kMinFall ? 0.25f * (m - g_l) : kMinFall;
      if (g > m) {
        if (g - m > fall) bright = 0;
        m = g;
        if (m - g_l >= kRise) risen = true;
      }
      if (g >= m - fall) {
        ++bright;
      } else if (risen) {
        break;
      }
    }
    if (bright < 2) continue;  // a single bright pixel: the ray clipped a corner of the ink
    if (!risen) continue;
    if (m < lowest) {
      white = lowest;
      lowest = m;
    } else if (m < white) {
      white = m;
    }
  }
  return white;
}

bool findPostWindow(const GrayView& image, int seed_u, int seed_v, int roi_half_px,
                    float threshold_gray, const PostWindowConfig& config, int& u0,
                    int& u1) noexcept {
  constexpr int kMaxSide = limits::kMaxBlobRoiSide;
  if (!image.contains(seed_u, seed_v) || config.row_step < 1) return false;
  const RoiBounds roi = clipRoi(image, seed_u, seed_v, roi_half_px);
  const int x0 = roi.u0, x1 = roi.u1, y0 = roi.v0, y1 = roi.v1;
  const int ith = static_cast<int>(std::ceil(threshold_gray));
  std::array<std::uint16_t, kMaxSide> dark{};  // per column of the ROI
  int rows = 0;
  for (int y = y0; y <= y1; y += config.row_step, ++rows) {
    const std::uint8_t* row = image.row(y);
    for (int x = x0; x <= x1; ++x) dark[static_cast<std::size_t>(x - x0)] += row[x] < ith;
  }
  const int need = static_cast<int>(std::ceil(config.min_dark_fraction * static_cast<float>(rows)));
  const auto post = [&](int x) { return dark[static_cast<std::size_t>(x - x0)] >= need; };
  if (post(seed_u)) return false;
  int left = x0, right = x1;
  bool bounded = false;
  for (int x = seed_u - 1; x >= x0; --x)
    if (post(x)) {
      left = x + 1;
      bounded = true;
      break;
    }
  for (int x = seed_u + 1; x <= x1; ++x)
    if (post(x)) {
      right = x - 1;
      bounded = true;
      break;
    }
  if (!bounded || static_cast<float>(right - left + 1) <
                      config.min_window_fraction * static_cast<float>(x1 - x0 + 1))
    return false;
  u0 = left;
  u1 = right;
  return true;
}

Status BlobExtractor::extract(const GrayView& image, float centre_u, float centre_v,
                              int roi_half_px, const BlobConfig& config, Blob& out) noexcept {
  return grow(image, centre_u, centre_v, roi_half_px, config, 0, out);
}

Status BlobExtractor::probe(const GrayView& image, float centre_u, float centre_v, int roi_half_px,
                            const BlobConfig& config, int max_pixels, Blob& out) noexcept {
  return grow(image, centre_u, centre_v, roi_half_px, config, max_pixels > 0 ? max_pixels : -1,
              out);
}

Status BlobExtractor::grow(const GrayView& image, float centre_u, float centre_v, int roi_half_px,
                           const BlobConfig& config, int probe_pixels, Blob& out) noexcept {
  const bool list_pixels = probe_pixels == 0;
  count_ = 0;
  roi_w_ = roi_h_ = 0;
  in_blob_ = kNoStamp;  // contains() is false until this call's blob is listed
  out = Blob{};
  SIGNLOC_RETURN_IF_ERROR(checkImage(image));
  if (!std::isfinite(centre_u) || !std::isfinite(centre_v))
    return Status(StatusCode::kInvalidArgument, "blob centre is not finite");
  const int cu = static_cast<int>(std::lround(centre_u));
  const int cv = static_cast<int>(std::lround(centre_v));
  if (!image.contains(cu, cv)) return Status(StatusCode::kOutOfRange, "blob centre outside image");
  const RoiBounds roi = clipRoi(image, cu, cv, roi_half_px);
  const int u0 = roi.u0, v0 = roi.v0, u1 = roi.u1, v1 = roi.v1;  // inclusive
  roi_u0_ = u0;
  roi_v0_ = v0;
  roi_w_ = u1 - u0 + 1;
  roi_h_ = v1 - v0 + 1;
  out.roi_u0 = u0;
  out.roi_v0 = v0;
  out.roi_w = roi_w_;
  out.roi_h = roi_h_;

  // g_L: darkest pixel of the 3x3 around the centre; it is also the seed.
  int su = cu, sv = cv;
  int g_min = 256;
  for (int dv = -1; dv <= 1; ++dv)
    for (int du = -1; du <= 1; ++du) {
      const int u = cu + du, v = cv + dv;
      if (u < u0 || u > u1 || v < v0 || v > v1) continue;
      const int g = image.at(u, v);
      if (g < g_min) {
        g_min = g;
        su = u;
        sv = v;
      }
    }
  out.seed_u = su;
  out.seed_v = sv;
  out.g_l = static_cast<float>(g_min);
  float th = config.alpha * out.g_l;
  if (th < config.threshold_min) th = config.threshold_min;
  if (th > config.threshold_max) th = config.threshold_max;
  if (config.fixed_threshold_gray > 0.0f) th = config.fixed_threshold_gray;
  out.threshold = th;
  if (!(static_cast<float>(g_min) < th))
    return Status(StatusCode::kNotFound, "candidate centre is not darker than the threshold");
  // The column window (BlobConfig::column_min_u / column_max_u), within the ROI.
  const int cu0 = std::max(u0, config.column_min_u), cu1 = std::min(u1, config.column_max_u);
  const bool windowed = cu0 > u0 || cu1 < u1;
  if (su < cu0 || su > cu1)
    return Status(StatusCode::kNotFound, "candidate centre is outside the blob's column window");

  const int ith = static_cast<int>(std::ceil(th));  // gray < th  <=>  gray < ceil(th) for ints
  // Cheap exact pre-test: when a walk from the seed over dark pixels, each step to a
  // 4-neighbour, reaches the ROI's edge, the blob touches it (the walked pixels are 4-connected
  // to the seed), so it is rejected without filling a (typically large, dark background)
  // region. Walks: the seed's row and column (straight runs), then monotone staircases (a step
  // along d1 when that pixel is dark, else along d2) into each quadrant. n1, n2: steps from the
  // seed to the ROI's edge along d1, d2.
  const std::uint8_t* const seed_px = &image.at(su, sv);
  const std::ptrdiff_t up = -image.stride, down = image.stride;
  const int to_l = su - u0, to_r = u1 - su, to_u = sv - v0, to_d = v1 - sv;
  const auto run = [&](std::ptrdiff_t d, int n) {
    const std::uint8_t* p = seed_px;
    while (n > 0 && p[d] < ith) {
      p += d;
      --n;
    }
    return n == 0;
  };
  const auto stair = [&](std::ptrdiff_t d1, int n1, std::ptrdiff_t d2, int n2) {
    const std::uint8_t* p = seed_px;
    while (n1 > 0 && n2 > 0) {
      if (p[d1] < ith) {
        p += d1;
        --n1;
      } else if (p[d2] < ith) {
        p += d2;
        --n2;
      } else {
        return false;
      }
    }
    return true;
  };
  // (The walks ignore the column window: a windowed blob skips them.)
  if (!windowed && (run(-1, to_l) || run(1, to_r) || run(up, to_u) || run(down, to_d) ||
      stair(1, to_r, down, to_d) || stair(down, to_d, -1, to_l) || stair(-1, to_l, up, to_u) ||
      stair(up, to_u, 1, to_r) || stair(1, to_r, up, to_u) || stair(up, to_u, -1, to_l) ||
      stair(-1, to_l, down, to_d) || stair(down, to_d, 1, to_r))) {
    out.touches_roi_edge = true;
    return Status(StatusCode::kNotFound, "blob touches the region of interest edge");
  }
  // The mask is not cleared: each call owns three fresh stamp values (pending < visited <
  // in_blob), and any value below `pending` is an older call's, i.e. unvisited.
  if (next_stamp_ > kMaxStamp) {
    mask_.fill(0);
    next_stamp_ = 1;
  }
  const std::uint16_t pending = next_stamp_, visited = next_stamp_ + 1;
  in_blob_ = static_cast<std::uint16_t>(next_stamp_ + 2);
  next_stamp_ = static_cast<std::uint16_t>(next_stamp_ + 3);
  auto state = [&](int u, int v) noexcept -> std::uint16_t& {
    return mask_[static_cast<std::size_t>(v - v0) * kMaxRoiSide + (u - u0)];
  };
  // Ink: below the threshold, or (smear bridge) below the across threshold on a short run
  // between two pixels below the threshold (BlobConfig::across_threshold_gray).
  const int ith_across = config.across_threshold_gray > th
                             ? static_cast<int>(std::ceil(config.across_threshold_gray))
                             : 0;
  auto ink_end = [&](int u, int v, int sign) noexcept {  // rows to ink along the run, 0: none
    for (int k = 1; k <= config.across_run_max_px; ++k) {
      const int y = v + sign * k;
      if (y < v0 || y > v1) return 0;
      const int g = image.at(u, y);
      if (g < ith) return k;
      if (g >= ith_across) return 0;
    }
    return 0;
  };
  auto ink = [&](int u, int v) noexcept {
    if (u < cu0 || u > cu1) return false;
    const int g = image.at(u, v);
    if (g < ith) return true;
    if (g >= ith_across) return false;
    const int above = ink_end(u, v, -1);
    if (above == 0) return false;
    const int below = ink_end(u, v, 1);
    return below > 0 && above + below - 1 <= config.across_run_max_px;
  };
  auto pixel = [](int u, int v) noexcept {
    return Pixel{static_cast<std::int16_t>(u), static_cast<std::int16_t>(v)};
  };
  // Pass 1, depth first (queue_ is the stack): does the 4-connected dark component of the seed
  // reach the ROI's edge? A blob reaching it is rejected whatever else it contains, and a depth
  // first walk reaches the edge of a large dark background region after about the distance to
  // it, where a breadth first fill visits about its square (filling such regions would be the
  // detector's most expensive non-SIFT step). Every ROI pixel is pushed at most once.
  // The neighbour toward the nearest ROI edge is pushed last, i.e. walked first. A dark pixel on
  // the edge ends the walk when it is found (it belongs to the component).
  int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
  {
    const int dist[4] = {u1 - su, su - u0, v1 - sv, sv - v0};
    int nearest = 0;
    for (int k = 1; k < 4; ++k)
      if (dist[k] < dist[nearest]) nearest = k;
    const int tu = du[nearest], tv = dv[nearest];
    du[nearest] = du[3];
    dv[nearest] = dv[3];
    du[3] = tu;
    dv[3] = tv;
  }
  std::size_t top = 0, component = 1;
  state(su, sv) = pending;
  queue_[top++] = pixel(su, sv);
  bool touches = su == u0 || su == u1 || sv == v0 || sv == v1;
  const std::size_t budget =
      probe_pixels > 0 ? static_cast<std::size_t>(probe_pixels) : ~std::size_t{0};
  while (top > 0 && !touches) {
    if (component > budget) {  // probe gave up: undecided, reported as "may pass"
      count_ = 0;
      out.pixel_count = static_cast<int>(component);
      return Status::ok();
    }
    const Pixel p = queue_[--top];
    for (int k = 0; k < 4; ++k) {
      const int u = p.u + du[k], v = p.v + dv[k];
      std::uint16_t& s = state(u, v);  // inside the ROI: p is not on its edge
      if (s >= pending) continue;
      if (ink(u, v)) {
        s = pending;
        queue_[top++] = pixel(u, v);
        ++component;
        if (u == u0 || u == u1 || v == v0 || v == v1) {
          touches = true;
          break;
        }
      } else {
        s = visited;
      }
    }
  }
  count_ = 0;
  if (touches) {
    out.pixel_count = static_cast<int>(component);
    out.touches_roi_edge = true;
    return Status(StatusCode::kNotFound, "blob touches the region of interest edge");
  }
  if (!list_pixels) {
    out.pixel_count = static_cast<int>(component);
    if (out.pixel_count < config.min_pixels)
      return Status(StatusCode::kNotFound, "blob too small to be an E");
    return Status::ok();
  }
  // Pass 2: the component is now exactly the `pending` pixels. List them in breadth first order
  // from the seed (neighbours +u, -u, +v, -v): the order the corner stage's farthest-point
  // searches break ties by, unchanged from the single-pass breadth first fill.
  state(su, sv) = in_blob_;
  queue_[count_++] = pixel(su, sv);
  for (std::size_t head = 0; head < count_; ++head) {
    const int u = queue_[head].u, v = queue_[head].v;
    const int nu[4] = {u + 1, u - 1, u, u};
    const int nv[4] = {v, v, v + 1, v - 1};
    for (int k = 0; k < 4; ++k) {
      std::uint16_t& s = state(nu[k], nv[k]);
      if (s != pending) continue;
      s = in_blob_;
      queue_[count_++] = pixel(nu[k], nv[k]);
    }
  }
  out.pixel_count = static_cast<int>(count_);
  if (out.pixel_count < config.min_pixels)
    return Status(StatusCode::kNotFound, "blob too small to be an E");
  return Status::ok();
}

}  // namespace signloc
