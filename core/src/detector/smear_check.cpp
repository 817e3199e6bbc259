#include "signloc/detector/smear_check.hpp"

#include <algorithm>
#include <cmath>

#include "signloc/detector/patch_ncc.hpp"
#include "signloc/math/finite.hpp"

namespace signloc {

namespace {

constexpr float kStepPx = 0.5f;
constexpr int kMaxSamples = 256;

// The point at fraction (a across, b down) of the E's box: bilinear in the corners.
Eigen::Vector2f boxPoint(const Quad& q, float a, float b) noexcept {
  return (1.0f - b) * ((1.0f - a) * q[0] + a * q[1]) + b * ((1.0f - a) * q[2] + a * q[3]);
}

// Edge width (pixels) on the profile from `p` along unit `n` (into the ink) over
// [-out_px, in_px]: (white - black) / steepest fall; < 0 when it leaves the image or has no
// contrast.
float edgeWidth(const GrayView& img, const Eigen::Vector2f& p, const Eigen::Vector2f& n,
                float out_px, float in_px, float black) noexcept {
  const int n0 = -static_cast<int>(out_px / kStepPx), n1 = static_cast<int>(in_px / kStepPx);
  if (n1 - n0 + 1 > kMaxSamples || n1 - n0 < 4) return -1.0f;
  float g[kMaxSamples];
  float white = 0.0f;
  for (int i = n0; i <= n1; ++i) {
    const Eigen::Vector2f x = p + (static_cast<float>(i) * kStepPx) * n;
    if (!(x.x() >= 0.0f && x.y() >= 0.0f && x.x() <= static_cast<float>(img.width - 1) &&
          x.y() <= static_cast<float>(img.height - 1)))
      return -1.0f;
    g[i - n0] = sampleBicubic(img, x.x(), x.y());
    if (i <= 0) white = std::max(white, g[i - n0]);
  }
  float steepest = 0.0f;  // fall over 1 px (2 samples), white outside -> black inside
  for (int i = 0; i + 2 <= n1 - n0; ++i) steepest = std::max(steepest, g[i] - g[i + 2]);
  const float contrast = white - black;
  if (!(contrast > 20.0f) || !(steepest > 0.0f)) return -1.0f;
  return std::min(contrast / steepest, 4.0f * (out_px + in_px));
}

float median(float* v, int n) noexcept {
  for (int i = 1; i < n; ++i)  // insertion sort: n <= 6, no recursion (stack budget)
    for (int j = i; j > 0 && v[j] < v[j - 1]; --j) std::swap(v[j], v[j - 1]);
  return n == 0 ? 0.0f : (n % 2 ? v[n / 2] : 0.5f * (v[n / 2 - 1] + v[n / 2]));
}

}  // namespace

SmearEstimate measureSmear(const GrayView& image, const SignSpec& spec, const Quad& q,
                           float black_gray) noexcept {
  SmearEstimate e;
  e.height_px = 0.5f * ((q[0] - q[2]).norm() + (q[1] - q[3]).norm());
  e.width_px = 0.5f * ((q[0] - q[1]).norm() + (q[2] - q[3]).norm());
  if (!(e.height_px > 1.0f) || !(e.width_px > 1.0f)) return e;
  const float h = e.height_px;
  const float stroke_b = static_cast<float>(spec.stroke_m / spec.e_height_m);
  // Left side: through the top, middle and bottom arms; normal pointing into the E.
  float left[3];
  int nl = 0;
  const Eigen::Vector2f down = (0.5f * ((q[2] - q[0]) + (q[3] - q[1]))).normalized();
  const Eigen::Vector2f right(down.y(), -down.x());
  const float arms[3] = {0.5f * stroke_b, 0.5f, 1.0f - 0.5f * stroke_b};
  for (float b : arms) {
    const float w = edgeWidth(image, boxPoint(q, 0.0f, b), right, 0.3f * h, 0.4f * h, black_gray);
    left[nl++] = w < 0.0f ? 0.0f : w;
  }
  // Top and bottom sides: normals pointing into the E (down at the top, up at the bottom).
  float top[6];
  int nt = 0;
  const Eigen::Vector2f across = (0.5f * ((q[1] - q[0]) + (q[3] - q[2]))).normalized();
  const Eigen::Vector2f into_top(-across.y(), across.x());
  for (float a : {0.25f, 0.5f, 0.75f}) {
    for (int side = 0; side < 2; ++side) {
      const Eigen::Vector2f n = side == 0 ? into_top : Eigen::Vector2f(-into_top);
      const float w = edgeWidth(image, boxPoint(q, a, static_cast<float>(side)), n, 0.3f * h,
                                0.3f * h, black_gray);
      top[nt++] = w < 0.0f ? 0.0f : w;
    }
  }
  e.across_left_px = median(left, nl);
  e.across_top_px = median(top, nt);
  return e;
}

float seedEdgeWidthPx(const GrayView& image, int u, int v, int du, int dv, float g_l,
                      int max_r) noexcept {
  constexpr float kRise = 24.0f, kMinFall = 12.0f;
  if (!image.contains(u, v)) return -1.0f;
  float m = g_l, prev = static_cast<float>(image.at(u, v)), steepest = 0.0f;
  bool risen = false;
  for (int t = 1; t <= max_r; ++t) {
    const int x = u + t * du, y = v + t * dv;
    if (!image.contains(x, y)) break;
    const float g = static_cast<float>(image.at(x, y));
    if (risen && g < m - std::max(kMinFall, 0.25f * (m - g_l))) break;
    if (g > m) {
      steepest = std::max(steepest, g - prev);
      m = g;
      if (m - g_l >= kRise) risen = true;
    }
    prev = g;
  }
  return risen && steepest > 0.0f ? (m - g_l) / steepest : -1.0f;
}

Status SmearCheckConfig::validate() const noexcept {
  if (!positiveFinite(max_smear_per_height))
    return Status(StatusCode::kInvalidArgument, "smear.max_smear_per_height must be positive");
  if (!nonNegativeFinite(max_smear_px))
    return Status(StatusCode::kInvalidArgument, "smear.max_smear_px must be >= 0");
  if (!(min_view_deg >= 0.0f && min_view_deg <= 90.0f))
    return Status(StatusCode::kInvalidArgument, "smear.min_view_deg must be in [0, 90]");
  if (!nonNegativeFinite(sharp_width_px))
    return Status(StatusCode::kInvalidArgument, "smear.sharp_width_px must be >= 0");
  return Status::ok();
}

bool isSmeared(const SmearEstimate& e, const SmearCheckConfig& c) noexcept {
  if (!c.enabled) return false;
  const float excess = std::max(e.across_left_px, e.across_top_px) - c.sharp_width_px;
  return excess > c.max_smear_px || excess > c.max_smear_per_height * e.height_px;
}

Status checkSmear(const SmearEstimate& e, const SmearCheckConfig& c,
                  const PoseSolution* solutions, int n) noexcept {
  if (!isSmeared(e, c)) return Status::ok();
  const double cos_max = std::cos(static_cast<double>(c.min_view_deg) * M_PI / 180.0);
  bool oblique = n > 0;
  for (int i = 0; i < n && oblique; ++i) {
    const double range = solutions[i].t.norm();
    // The camera seen from the sign: -R^T t; its angle to the face normal (z of {E}).
    const double cos_view =
        range > 0.0 ? std::fabs(solutions[i].R.col(2).dot(solutions[i].t)) / range : 1.0;
    oblique = cos_view <= cos_max;
  }
  return oblique ? Status::ok()
                 : Status(StatusCode::kNotFound, "E edges smeared beyond reliable corners");
}

}  // namespace signloc
