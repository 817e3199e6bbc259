// The red ring around the white disc, checked on a candidate whose E passed the NCC (verifier
// stage after patch_ncc.hpp; docs/detector.md, "Ring check"). An E alone (an EXIT plate, text)
// matches the template as well as the sign does; the ring is what makes it the sign.
//
// The four corners p0..p3 give the homography H from the sign plane (x, y in {E}, metres) to
// undistorted normalised image coordinates. Along kRingDirections directions phi_k around the
// disc centre, two points are sampled (bicubic, distorted pixels):
//   W_k at r_w = (|p0| + white_radius_m) / 2  — on the white disc, between the E and the ring;
//   R_k at r_r = (white_radius_m + disc_radius_m) / 2  — the middle of the red ring (beside a
//       clipped W_k the darkest of it and two samples to either side, ring_band_fraction).
// The ring is dark in 8-bit gray (sign.md: ring ~82, white ~240, E ~20). Direction k shows the
// ring when
//   W_k - B >= min_white_contrast * (P_W - B)   (W_k really is the white disc), and
//   W_k - R_k >= min_ring_depth * (W_k - B)     (the ring is darker than the disc beside it),
// with B / P_W the mean of the resampled E patch over the template's black / white pixels. A
// direction passing the first test but not the second has no ring (white where the ring must
// be), when its disc sample is bright (W_k - B >= min_no_ring_white_contrast * (P_W - B)); one
// failing the first, or without the ring and dim, is unknown (an occluder, a shade edge, outside
// the frame). Both
// tests compare points a few pixels apart, so a lit/shaded half of the sign scales W_k, R_k
// together and leaves them unchanged. The sign is accepted when every no-ring direction lies in
// one arc of at most max_failed_arc_directions directions (one occluded or clipped sector) and
// the ring is seen in at least half of the directions; an E on a white field has no ring on
// several sides (the field's corners are white where the ring must be). Heap-free;
// 2 x kRingDirections bicubic samples.
#pragma once

#include "signloc/detector/corners.hpp"
#include "signloc/detector/patch_ncc.hpp"
#include "signloc/detector/sign_spec.hpp"
#include "signloc/geometry/camera_model.hpp"
#include "signloc/image.hpp"
#include "signloc/status.hpp"

namespace signloc {

/// Directions around the disc at which the ring is sampled (11.25 degrees apart).
inline constexpr int kRingDirections = 32;

struct RingCheckConfig {
  /// Run the check (a candidate without the ring is rejected with kNotFound).
  bool enabled = true;
  /// Required depth of the ring below the white disc beside it, as a fraction of that disc's
  /// contrast above the E's black (W - R >= depth (W - B)). The sign's colours give 0.72; blur
  /// and defocus at 3 px ring width bring it to ~0.4. In (0, 1).
  float min_ring_depth = 0.25f;
  /// Where the disc sample is clipped (W_k >= clipped_white_gray), R_k is the darkest of three
  /// ring samples: the ring's middle and ring_band_fraction of the ring's width to either side
  /// (0, the default: the middle alone). An over-exposed sign (the auto-exposure metering a
  /// darker scene) has its white clipped, which thins the E: its edges sit ~0.5 px inside, and
  /// the homography's extrapolation from the E to the ring (0.08 -> 0.225 m) puts the middle of
  /// a 3.5 px ring on the disc's white on the far side. Off by default: at 0.3, paper-5-real's
  /// own frames (bench_detector --scenario, seeds 1-3) go from 85.6 to 93.8 % of E >= 16 px,
  /// but the signs it adds are those thinned Es (range biased long): scripts/eval-real 20 goes
  /// from 20 to 19 seeds met (mean of maxima 0.208 -> 0.216 m; docs/camera-defects.md).
  /// Unclipped, the middle alone in any case: a ring missed at its middle there means corners
  /// that far off (the band on every direction: 9 px blur's corner RMS 0.344 -> 0.478 px).
  /// clipped_white_gray in (0, 256] (256: never); ring_band_fraction in [0, 0.5), the band
  /// inside the ring.
  float clipped_white_gray = 250.0f;
  float ring_band_fraction = 0.0f;
  /// Required contrast of the disc sample above the E's black, as a fraction of the E patch's
  /// white-minus-black (W - B >= f (P_W - B)); below it the direction does not see the disc (a
  /// shade edge, an occluder, the field's edge). In [0, 1).
  float min_white_contrast = 0.25f;
  /// A direction without the ring counts as "no ring" only when its disc sample is at least this
  /// bright (W - B >= f (P_W - B), f >= min_white_contrast); a dimmer one is unknown. A dark
  /// post or person over the disc is one level at W and at R (no ring, were it the disc's
  /// white) but dimmer than the disc: bench_detector --defects 300, "beside the E": 0.25 (the
  /// contrast test alone) -> 80.4 %, 0.5 -> 89.9 % of E >= 16 px; every other row and the
  /// distractors unchanged. In [min_white_contrast, 1].
  float min_no_ring_white_contrast = 0.5f;
  /// Largest arc (in directions of kRingDirections) that may hold every no-ring direction:
  /// 8 = 90 degrees, one sector covered by a light occluder. In [0, kRingDirections).
  int max_failed_arc_directions = 8;

  /// Errors name the field.
  [[nodiscard]] Status validate() const noexcept;
};

struct RingCheckResult {
  int ring_directions = 0;    ///< directions where the ring is seen
  int failed_directions = 0;  ///< directions with the disc but no ring beyond it
  int failed_arc = 0;         ///< smallest circular arc (directions) holding all of them
  float black = 0.0f;         ///< B: the E's black level in the patch
  float white = 0.0f;         ///< P_W: the E patch's white level
};

/// kOk when the ring is present (out filled), kNotFound when it is not (out filled),
/// kInvalidArgument when the corners do not give a homography (degenerate or not finite).
/// `patch` is the quad's 64 x 64 resample (resampleQuad), `templ` the template (renderTemplate).
[[nodiscard]] Status checkRing(const GrayView& image, const CameraModel& camera,
                               const SignSpec& spec, const Quad& corners, const Patch& patch,
                               const Patch& templ, const RingCheckConfig& config,
                               RingCheckResult& out) noexcept;

}  // namespace signloc
