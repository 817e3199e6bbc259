// Blur-aware photometric refinement of an E's quad (docs/detector.md, "Blur refinement").
// A horizontal motion blur of L px spreads each of the E's edges over L px, so edge-line fits
// place the corners up to L / 2 off and a near-frontal pose turns by degrees. Here the quad
// p0..p3 and L are fitted to the image directly: the model of pixel (u, v) is
//   M(u, v) = a * (1 / L) * integral over s in [-L/2, L/2] of T(H^-1 (u + s, v)) ds + b,
// T the sign's surface (black E, white disc, red ring's gray, sampled at configure time), H the homography taking the E's unit box to the quad, a / b a free gain and
// offset. Levenberg–Marquardt on (p0..p3, L, a, b) minimises the sum of squared differences
// over the quad's bounding box widened by L / 2 + `margin_px` along u (the smear's reach) and
// `margin_px` along v. Pixels: (0, 0) is the top-left pixel's centre. Heap-free, fixed-size.
#pragma once

#include <array>

#include "signloc/detector/corners.hpp"
#include "signloc/detector/sign_spec.hpp"
#include "signloc/image.hpp"
#include "signloc/status.hpp"

namespace signloc {

struct BlurRefineConfig {
  /// Off (the default): no refinement (the verifier's quads as the edge fits give them). On: each
  /// smeared candidate costs 0.9 (E 16 px) to 3.6 ms (E 100 px) more (numeric Jacobian), which the
  /// verifier's step gate bounds only under a frame budget (docs/camera-defects.md).
  bool enabled = false;
  /// Levenberg–Marquardt steps (each: 10 model evaluations over the ROI).
  int max_iterations = 10;
  /// ROI margin beyond the quad and the smear's reach, pixels.
  float margin_px = 2.0f;
  /// Finite-difference step of the corners and of L, pixels.
  float step_px = 0.1f;
  /// The fit is kept when the model explains this fraction of the ROI's variance (R^2 of the
  /// model's NCC with the image, in [0, 1]).
  float min_r2 = 0.85f;
  /// ... and no corner moved more than this fraction of the E's height.
  float max_corner_move_per_height = 0.25f;
  /// Candidates refined: the blob seed's edges at least `min_seed_smear_px` wide along u and
  /// `min_seed_smear_ratio` times as wide as along v (seedEdgeWidthPx; the smear bridge's test).
  float min_seed_smear_px = 3.0f;
  float min_seed_smear_ratio = 2.0f;
  /// ... and the left side's measured smear (measureSmear) less the smear template's sharp width
  /// (LocalLightConfig::smear_template_sharp_px), L's start, at least this, pixels: a sharp E's
  /// seed beside a corner can pass the seed test, not this (held-out clean renders it flags: <= 1.35).
  float min_smear_px = 1.5f;
  /// A kept fit replaces the smear checks (the bridge's isSmeared, the smear bridge's and
  /// checkSmear's view limit): its corners carry no smear bias.
  bool replaces_smear_checks = true;
  /// Rows of the ROI at most this many (taller ROIs are sampled every k-th row); bounds the cost.
  int max_rows = 48;

  /// kInvalidArgument naming the field ("blur_refine.<field> ...") when a field is out of range.
  [[nodiscard]] Status validate() const noexcept;
};

/// The sign's surface (E, white disc, ring; beyond the disc: the ring's gray) on a square grid
/// of `kCellM` cells centred on the E: sample (i, j) at x = (j - (kSide - 1) / 2) kCellM,
/// y = ((kSide - 1) / 2 - i) kCellM in {E}, each the mean of 4 x 4 sub-samples over its cell.
struct BlurRefineTemplate {
  static constexpr int kSide = 127;
  static constexpr double kCellM = 0.004;
  std::array<float, static_cast<std::size_t>(kSide) * kSide> gray{};
  float paper = 0.0f;
  float width_cells = 0.0f, height_cells = 0.0f;  ///< the E's box, cells
};

void renderBlurRefineTemplate(const SignSpec& spec, BlurRefineTemplate& out) noexcept;

struct BlurRefineResult {
  Quad corners = zeroQuad();
  float smear_px = 0.0f;  ///< fitted L, pixels along u
  float r2 = 0.0f;        ///< fraction of the ROI's variance the model explains
  int iterations = 0;
  bool kept = false;      ///< r2 and the corner moves within the limits
};

/// Fits quad `start` (p0 top-left, p1 top-right, p2 bottom-left, p3 bottom-right) and the smear
/// `smear_px` (L's start, pixels along u) to `image`. kOk with `out` filled (out.kept: the fit
/// may replace `start`); kNotFound when the ROI leaves the image or is degenerate.
[[nodiscard]] Status refineQuadUnderBlur(const GrayView& image, const BlurRefineTemplate& tmpl,
                                         const Quad& start, float smear_px,
                                         const BlurRefineConfig& config,
                                         BlurRefineResult& out) noexcept;

}  // namespace signloc
