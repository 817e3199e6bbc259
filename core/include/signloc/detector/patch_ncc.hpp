// Patch resampling and normalized cross-correlation, the core of verification (paper §3.1,
// driven by verifier.hpp). The quadrilateral p0..p3 is resampled to a 64 x 64 patch
// exactly as the paper describes: 64 equally spaced points on the left side (p0 -> p2) and on
// the right side (p1 -> p3) define 64 "horizontal" segments; 64 points on the top (p0 -> p1) and
// bottom (p2 -> p3) sides define 64 "vertical" segments; patch pixel (row i, column j) is the
// intersection of horizontal segment i and vertical segment j, sampled with bicubic
// interpolation (Keys, a = -0.5). Row 0 / column 0 lie on the E's top / left edge.
// The patch is compared with a template rendered from the sign spec with the same sampling, by
// normalized cross-correlation in [-1, 1]; a detection needs NCC >= threshold.
#pragma once

#include <array>

#include "signloc/detector/corners.hpp"
#include "signloc/detector/sign_spec.hpp"
#include "signloc/image.hpp"
#include "signloc/limits.hpp"

namespace signloc {

inline constexpr int kPatchSide = limits::kPatchSide;
using Patch = std::array<float, static_cast<std::size_t>(kPatchSide) * kPatchSide>;

/// Bicubic (Keys a = -0.5) sample at (u, v), clamped at the image border.
float sampleBicubic(const GrayView& image, float u, float v) noexcept;

/// The paper's 64 x 64 resampling of quad (p0, p1, p2, p3) into `out` (row-major).
void resampleQuad(const GrayView& image, const Quad& quad, Patch& out) noexcept;

/// Template: the E of `spec` sampled on the same 64 x 64 grid of its bounding box, each sample
/// the mean of 8 x 8 sub-samples over its grid cell (anti-aliased).
void renderTemplate(const SignSpec& spec, Patch& out) noexcept;

/// `in` smeared along its rows by a box `length_cols` columns long (a horizontal motion blur
/// seen through the quad), the columns beyond the patch at `outside_gray` (the paper around the
/// E); each output sample the box's mean of the row taken as piecewise constant per column.
/// A length of at most 0.01 columns copies `in`.
void smearAlongRows(const Patch& in, float length_cols, float outside_gray, Patch& out) noexcept;
/// The same along its columns (a vertical motion blur), the rows beyond the patch at
/// `outside_gray`.
void smearAlongColumns(const Patch& in, float length_rows, float outside_gray,
                       Patch& out) noexcept;

/// Normalized cross-correlation of two patches, in [-1, 1]; 0 when either is constant.
float normalizedCrossCorrelation(const Patch& a, const Patch& b) noexcept;

/// The NCC with each half of the patch normalized on its own, for a sign whose halves are lit
/// differently (a shade edge across it): the left / right halves (columns < 32, >= 32) and the
/// top / bottom halves, each pair's two NCCs averaged with the template's variance in each half
/// as weights; the larger pair. In [-1, 1]; equals the NCC when the halves share gain and offset
/// only up to the per-half normalization.
float halvesNormalizedCrossCorrelation(const Patch& a, const Patch& b) noexcept;

}  // namespace signloc
