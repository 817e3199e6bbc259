// Blur-aware photometric refinement of an E's quad (docs/detector.md, "Blur refinement").
// A horizontal motion blur of L px spreads each of the E's edges over L px, so edge-line fits
// place the corners up to L / 2 off and a near-frontal pose turns by degrees. Here the quad
// p0..p3 and L are fitted to the image directly: the model of pixel (u, v) is
//   M(u, v) = a * (1 / L) * integral over s in [-L/2, L/2] of T(H^-1 (u + s, v)) ds + b,
// T the sign's surface (black E, white disc, red ring's gray, sampled at configure time), H
// the homography taking the E's unit box to the quad, a / b a free gain and offset.
// Levenberg–Marquardt on (p0..p3, L, a, b), with M's exact derivatives (the bilinear
// surface's gradient through dH^-1 / d corner, and the box's ends for L), minimises the sum
// of squared differences over the quad's bounding box widened by L / 2 + `margin_px` along u
// (the smear's reach) and `margin_px` along v. Pixels: (0, 0) is the top-left pixel's centre.
// Heap-free, fixed-size.
#pragma once

#include <array>
#include <cstdint>

#include "signloc/detector/corners.hpp"
#include "signloc/detector/sign_spec.hpp"
#include "signloc/image.hpp"
#include "signloc/status.hpp"

namespace signloc {

struct BlurRefineConfig {
  /// On (the default): smeared candidates past the NCC get their quad fitted (analytic
  /// Jacobian; cost per fit in docs/camera-defects.md). Off: the quads the edge fits give.
  bool enabled = true;
  /// Levenberg–Marquardt steps (each: one model pass with its derivatives, one without).
  int max_iterations = 10;
  /// ROI margin beyond the quad and the smear's reach, pixels.
  float margin_px = 2.0f;
  /// Steps end when no corner and not L moves more than this, pixels.
  float converged_px = 0.01f;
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
  /// Below this start L (pixels) the ring check (VerifierConfig::ring) runs on the edge fits'
  /// quad before the fit (and on the fitted quad after it): an E without the ring costs no fit.
  /// A longer smear moves that quad too far for the ring (all-first: 9 px recall 92.6 -> 86.5 %).
  float ring_first_below_smear_px = 4.0f;
  /// Rows of the ROI at most this many: a taller one is fitted on k x k box means of the image
  /// (k the least that brings it within); bounds the cost. In [4, 128].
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

/// refineQuadUnderBlur's row buffers (about 45 KiB: kept off the stack, whose per-thread budget is
/// 32 KiB, in the caller's object).
struct BlurRefineWorkspace {
  static constexpr int kMaxCols = 160;  ///< ROI columns
  static constexpr int kMaxFine = 512;  ///< fine samples (0.5 px apart) along a row
  static constexpr int kCorners = 8;    ///< p0..p3 as (u, v)
  static constexpr int kMaxRows = 128;  ///< BlurRefineConfig::max_rows' bound
  std::array<float, kMaxFine> cum{};    ///< the row's integral up to each fine sample
  /// d cum / d corner coordinate, sample-major (the 8 of a sample side by side: one vector op).
  std::array<std::array<float, kCorners>, kMaxFine> dcum{};
  std::array<float, kMaxCols> model{};  ///< the model's row (no gain / offset)
  std::array<std::array<float, kMaxCols>, kCorners + 1> dmodel{};  ///< d model / d (corners, L)
  std::array<float, kMaxCols> residual{};  ///< gain * model + offset - image
  /// k x k box means of a tall ROI (BlurRefineConfig::max_rows), row-major.
  std::array<std::uint8_t, static_cast<std::size_t>(kMaxCols) * (kMaxRows + 8)> coarse{};
};

/// Fits quad `start` (p0 top-left, p1 top-right, p2 bottom-left, p3 bottom-right) and the smear
/// `smear_px` (L's start, pixels along u) to `image`. kOk with `out` filled (out.kept: the fit
/// may replace `start`); kNotFound when the ROI leaves the image or is degenerate.
[[nodiscard]] Status refineQuadUnderBlur(const GrayView& image, const BlurRefineTemplate& tmpl,
                                         const Quad& start, float smear_px,
                                         const BlurRefineConfig& config,
                                         BlurRefineWorkspace& work,
                                         BlurRefineResult& out) noexcept;

}  // namespace signloc
