// Smear of the E's edges (motion blur, defocus) measured on the image through its corners, and
// the rejection of signs whose corners the smear makes unreliable (docs/camera-defects.md).
// An edge of contrast C smeared by a box of length L along its normal rises with slope C / L,
// whatever the stroke behind it; its width is therefore measured as (W - B) / steepest slope,
// W the white beside the E on the profile, B the E's black (the blob's darkest pixel). Profiles
// run along the normals of the left side (through the three arms: ink on the inside for half an
// E height) and of the top and bottom sides (at 1/4, 1/2, 3/4 of the width). Heap-free.
#pragma once

#include "signloc/detector/corners.hpp"
#include "signloc/detector/sign_pose.hpp"
#include "signloc/detector/sign_spec.hpp"
#include "signloc/image.hpp"
#include "signloc/status.hpp"

namespace signloc {

struct SmearCheckConfig {
  /// Off by default: on held-out renders it drops more correct than wrong poses except at 9 px
  /// of blur (docs/camera-defects.md, "Tried"); the smear is measured either way.
  bool enabled = false;
  /// A sign is "smeared" when the smear across its left side or across its top / bottom, less
  /// `sharp_width_px`, exceeds `max_smear_px` or this fraction of its E height (pixels / pixels):
  /// its corners are biased by a fraction of the smear (bench_detector --defects: 9 px of
  /// horizontal blur, 1.4 px corner RMS), and a biased width turns into a large rotation error
  /// near frontal (detections with a wrong pose: 50 % at 9 px, mostly within 35 deg of frontal).
  float max_smear_per_height = 0.15f;
  float max_smear_px = 4.0f;
  /// Width of a sharp edge as measured here (pixel footprint, lens, resampling), pixels.
  float sharp_width_px = 1.5f;
  /// A smeared sign is kept only when every pose solution views it at least this far from
  /// frontal (degrees), where a width bias moves the rotation little; without a pose, never.
  float min_view_deg = 40.0f;

  /// kInvalidArgument naming the field ("smear.<field> ...") when a field is out of range.
  [[nodiscard]] Status validate() const noexcept;
};

struct SmearEstimate {
  float across_left_px = 0.0f;  ///< edge width along the left side's normal (median of 3)
  float across_top_px = 0.0f;   ///< along the top and bottom sides' normals (median of 6)
  float height_px = 0.0f;       ///< |p0 p2|, |p1 p3| mean
  float width_px = 0.0f;        ///< |p0 p1|, |p2 p3| mean
};

/// Measures the smear of the E with corners `corners` (p0 top-left, p1 top-right, p2
/// bottom-left, p3 bottom-right) whose black is `black_gray`. Profiles leaving the image count
/// as sharp (no evidence of smear).
SmearEstimate measureSmear(const GrayView& image, const SignSpec& spec, const Quad& corners,
                           float black_gray) noexcept;

/// Width (pixels) of the first edge from the dark seed (u, v) of gray `g_l` along the integer
/// step (du, dv), at most `max_r` steps inside the image: (W - g_l) / the steepest rise over one
/// step, W the running maximum up to its first fall of more than max(12, 0.25 (W - g_l)) after
/// a rise of 24 (the first bright plateau, as localWhiteLevel()). -1 when it never rose 24.
float seedEdgeWidthPx(const GrayView& image, int u, int v, int du, int dv, float g_l,
                      int max_r) noexcept;

/// `e` exceeds `config`'s limits on either axis (false when the check is disabled).
bool isSmeared(const SmearEstimate& e, const SmearCheckConfig& config) noexcept;

/// kNotFound for a smeared sign (isSmeared) unless each of the `n` pose solutions (R, t: {E} into
/// {C}) views it at least `config.min_view_deg` from frontal; `n` = 0: no pose, rejected.
[[nodiscard]] Status checkSmear(const SmearEstimate& e, const SmearCheckConfig& config,
                                const PoseSolution* solutions, int n) noexcept;

}  // namespace signloc
