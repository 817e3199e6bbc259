#include "signloc/detector/blob.hpp"

#include <cmath>

namespace signloc {

Status BlobExtractor::extract(const GrayView& image, float centre_u, float centre_v,
                              int roi_half_px, const BlobConfig& config, Blob& out) noexcept {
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
  if (roi_half_px < 2) roi_half_px = 2;
  if (2 * roi_half_px + 1 > kMaxRoiSide) roi_half_px = (kMaxRoiSide - 1) / 2;
  int u0 = cu - roi_half_px, v0 = cv - roi_half_px;
  int u1 = cu + roi_half_px, v1 = cv + roi_half_px;  // inclusive
  if (u0 < 0) u0 = 0;
  if (v0 < 0) v0 = 0;
  if (u1 > image.width - 1) u1 = image.width - 1;
  if (v1 > image.height - 1) v1 = image.height - 1;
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
  out.threshold = th;
  if (!(static_cast<float>(g_min) < th))
    return Status(StatusCode::kNotFound, "candidate centre is not darker than the threshold");

  const int ith = static_cast<int>(std::ceil(th));  // gray < th  <=>  gray < ceil(th) for ints
  // Cheap exact pre-test: when the seed's row or column is below the threshold all the way to
  // the ROI's edge, the blob touches it (those pixels are 4-connected to the seed), so it is
  // rejected without clearing the mask or filling a (typically large, dark background) region.
  // Whether the dark run from the seed in direction (du, dv) reaches that side of the ROI.
  const auto runReachesEdge = [&](int du, int dv) {
    int u = su, v = sv;
    while (u + du >= u0 && u + du <= u1 && v + dv >= v0 && v + dv <= v1 &&
           image.at(u + du, v + dv) < ith) {
      u += du;
      v += dv;
    }
    return (du < 0 && u == u0) || (du > 0 && u == u1) || (dv < 0 && v == v0) || (dv > 0 && v == v1);
  };
  if (runReachesEdge(-1, 0) || runReachesEdge(1, 0) || runReachesEdge(0, -1) ||
      runReachesEdge(0, 1)) {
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
  auto pixel = [](int u, int v) noexcept {
    return Pixel{static_cast<std::int16_t>(u), static_cast<std::int16_t>(v)};
  };
  // Pass 1, depth first (queue_ is the stack): does the 4-connected dark component of the seed
  // reach the ROI's edge? A blob reaching it is rejected whatever else it contains, and a depth
  // first walk reaches the edge of a large dark background region after about the distance to
  // it, where a breadth first fill visits about its square (the fill of such regions was the
  // detector's most expensive non-SIFT step). Every ROI pixel is pushed at most once.
  std::size_t top = 0, component = 1;
  state(su, sv) = pending;
  queue_[top++] = pixel(su, sv);
  bool touches = false;
  while (top > 0) {
    const Pixel p = queue_[--top];
    const int u = p.u, v = p.v;
    if (u == u0 || u == u1 || v == v0 || v == v1) {
      touches = true;
      break;
    }
    const int nu[4] = {u + 1, u - 1, u, u};
    const int nv[4] = {v, v, v + 1, v - 1};
    for (int k = 0; k < 4; ++k) {
      std::uint16_t& s = state(nu[k], nv[k]);  // inside the ROI: (u, v) is not on its edge
      if (s >= pending) continue;
      if (image.at(nu[k], nv[k]) < ith) {
        s = pending;
        queue_[top++] = pixel(nu[k], nv[k]);
        ++component;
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
