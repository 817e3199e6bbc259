#include "signloc/detector/blob.hpp"

#include <cmath>

namespace signloc {

Status BlobExtractor::extract(const GrayView& image, float centre_u, float centre_v,
                              int roi_half_px, const BlobConfig& config, Blob& out) noexcept {
  count_ = 0;
  roi_w_ = roi_h_ = 0;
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
  for (int y = 0; y < roi_h_; ++y) {
    std::uint8_t* m = &mask_[static_cast<std::size_t>(y) * kMaxRoiSide];
    for (int x = 0; x < roi_w_; ++x) m[x] = 0;
  }
  // Breadth-first flood fill; every ROI pixel is enqueued at most once (marked when pushed).
  auto mark = [&](int u, int v) noexcept {
    mask_[static_cast<std::size_t>(v - v0) * kMaxRoiSide + (u - u0)] = kInBlob;
    queue_[count_++] = Pixel{static_cast<std::int16_t>(u), static_cast<std::int16_t>(v)};
  };
  auto state = [&](int u, int v) noexcept -> std::uint8_t& {
    return mask_[static_cast<std::size_t>(v - v0) * kMaxRoiSide + (u - u0)];
  };
  mark(su, sv);
  bool touches = false;
  for (std::size_t head = 0; head < count_; ++head) {
    const int u = queue_[head].u, v = queue_[head].v;
    // A blob reaching the ROI's edge is rejected whatever else it contains: stop filling (the
    // fill of a dark background region was the detector's most expensive non-SIFT step).
    if (u == u0 || u == u1 || v == v0 || v == v1) {
      touches = true;
      break;
    }
    const int nu[4] = {u + 1, u - 1, u, u};
    const int nv[4] = {v, v, v + 1, v - 1};
    for (int k = 0; k < 4; ++k) {
      if (nu[k] < u0 || nu[k] > u1 || nv[k] < v0 || nv[k] > v1) continue;
      std::uint8_t& s = state(nu[k], nv[k]);
      if (s != 0) continue;
      if (image.at(nu[k], nv[k]) < ith) {
        mark(nu[k], nv[k]);
      } else {
        s = kVisited;
      }
    }
  }
  out.pixel_count = static_cast<int>(count_);
  out.touches_roi_edge = touches;
  if (touches) return Status(StatusCode::kNotFound, "blob touches the region of interest edge");
  if (out.pixel_count < config.min_pixels)
    return Status(StatusCode::kNotFound, "blob too small to be an E");
  return Status::ok();
}

}  // namespace signloc
