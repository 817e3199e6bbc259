// Visual odometry from a downward-looking ground camera (the paper's second sensor: Machado &
// Pereira 2006): consecutive frames -> the ground's image motion -> the robot's (v, omega).
//
// Method: phase correlation (Kuglin & Hines 1975) on two kGroundPatchSide x kGroundPatchSide
// patches, one left and one right of the principal point, with sub-pixel peak fitting after
// Foroosh, Zerubia & Berthod 2002. Each patch gives the ground texture's image translation d_k;
// the two translations, back-projected onto the ground plane at the camera's nominal height,
// are two point correspondences from which a 2-D rigid motion (translation t, rotation phi) of
// the robot follows in closed form (two-point Procrustes).
//
// Why phase correlation and not KLT / ECC: a ground texture is a dense random field without
// corners to track, and the image motion between frames is large (up to ~20 px at 0.6 m/s): a
// KLT/ECC alignment then needs a pyramid and iterations whose count (and cost) depends on the
// image, while phase correlation finds any shift up to half the patch in one fixed-cost pass
// (two 64x64 complex FFTs per frame: the two real patches share one complex transform), and its
// normalised peak height is directly the quality figure (1 = pure shift, ~0.05 = no match).
//
// Frames:
//   image: u right, v down, pixels (centre of the top-left pixel = (0, 0)).
//   {R}: x forward, y left, z up; the ground is z_R = 0, the camera's optical axis points down.
//   The camera's yaw_rad rotates the image about the optical axis: at 0 the image's "up" (-v)
//   looks along +x_R and its "right" (+u) along -y_R.
// Motion: the content of the current frame at P + d_k is the ground the previous frame showed
// at P (d_k = the texture's image displacement); the robot moved by t (in the previous {R}) and
// turned by phi: a ground point g (previous {R}) is at g' = R(-phi) (g - t) in the current one.
//
// Uncertainty: the metric scale is height / focal length, so the camera's height changing as
// the robot bumps (the paper's noise source) scales v: sigma_v^2 = (v sigma_h / h)^2 +
// (sigma_px h / (f dt))^2, with sigma_px the sub-pixel noise at the measured peak strength.
//
// Heap-free: the spectra, window and twiddles live in the object (~100 KB: create it once, at
// initialisation, not on a small stack); update() does not allocate.
#pragma once

#include <array>
#include <complex>
#include <cstdint>

#include "signloc/filter/odometry.hpp"
#include "signloc/image.hpp"
#include "signloc/limits.hpp"
#include "signloc/status.hpp"

namespace signloc::odometry {

/// Pinhole model of the ground camera (distortion is ignored: the patches lie near the centre)
/// and its mounting on the robot.
struct GroundCameraModel {
  int width = 160;  ///< frame size the camera delivers, pixels (<= limits::kMaxGroundImage*)
  int height = 120;
  double fx_px = 120.0, fy_px = 120.0, cx_px = 79.5, cy_px = 59.5;
  double x_m = 0.0;       ///< optical centre in {R}, forward of the wheel axle's midpoint
  double y_m = 0.0;       ///< optical centre in {R}, left
  double height_m = 0.2;  ///< nominal height of the optical centre above the ground
  double yaw_rad = 0.0;   ///< image rotation about the optical axis (0: image up = forward)
};

struct GroundVoConfig {
  GroundCameraModel camera{};
  /// Std of the camera's height about its nominal value (bumps, suspension), metres: the
  /// estimate's relative scale uncertainty is height_sigma_m / height_m.
  double height_sigma_m = 0.005;
  /// Std of one patch shift at a perfect correlation peak (1.0), pixels; it grows as
  /// 1 / peak for weaker peaks. Measured on the simulated textures (docs/visual-odometry.md).
  double pixel_sigma_px = 0.05;
  /// A patch whose normalised phase-correlation peak is below this is no match (frame rejected:
  /// kWeakPeak). Noise-only correlations peak at ~0.03-0.06 on 64x64 patches.
  double min_peak = 0.12;
  /// Std of a patch's gray levels below this (sensor noise alone is ~2) = no texture (frame
  /// rejected: kTextureless, before correlating).
  double min_texture_gray = 3.0;
  /// Largest accepted patch shift, pixels (of the 32 phase correlation can represent): beyond
  /// it the windowed patches overlap too little for a reliable peak (kTooFast).
  double max_shift_px = 20.0;
  /// Largest accepted change of the two patches' distance between the frames, pixels: a
  /// rigid ground motion keeps it, a height change between the frames scales it (1 % of the
  /// height: 0.64 px), a mismatch gives several pixels (kInconsistent).
  double max_rigidity_error_px = 3.0;
  /// Longest accepted interval between two frames, seconds; longer ones restart (kGap).
  double max_dt_s = 0.25;
  /// The robot does not slide sideways (a differential drive on grip): its lateral motion is
  /// then zero and the sideways image motion of a camera ahead of the axle measures the
  /// rotation with the lever arm x_m, ~4x more precisely than the two patches' baseline alone;
  /// both are fused by their variances. false = the plain rigid fit (lateral_mps measured).
  bool no_sideslip = true;
  /// An interval longer than this many times the previous accepted one counts as dropped
  /// frame(s) (droppedFrameCount()); the estimate over it is still made when it passes.
  double drop_factor = 1.5;
  /// Bound on the acceleration of the ground under the patches, m/s^2. Phase correlation
  /// measures a shift modulo the patch (kN px): from the last accepted shift rate r, over dt
  /// the ground moves at most (r + a dt / 2) dt; an interval over which that reaches
  /// kN - max_shift_px (the smallest shift aliasing into the accepted range) restarts (kGap).
  double max_accel_mps2 = 3.0;
};

/// Why a frame gave no velocity (kOk: it did).
enum class GroundVoVerdict : std::uint8_t {
  kOk = 0,
  kFirstFrame,     ///< nothing to compare with yet (also after a gap)
  kBadFrame,       ///< wrong size / empty image, or time not advancing
  kGap,            ///< interval longer than max_dt_s, or long enough to alias (max_accel_mps2)
  kTextureless,    ///< a patch has too little texture
  kWeakPeak,       ///< a patch's correlation peak is below min_peak
  kTooFast,        ///< a patch shift beyond max_shift_px
  kInconsistent,   ///< the two patch shifts do not fit one rigid motion
};
const char* toString(GroundVoVerdict verdict) noexcept;

/// One frame's result. The figures (texture, peak, shift) are filled as far as computed.
struct GroundVoEstimate {
  GroundVoVerdict verdict = GroundVoVerdict::kFirstFrame;
  VelocitySample velocity{};   ///< robot v, omega over [previous frame, this frame]
  double lateral_mps = 0.0;    ///< sideways velocity along y_R (0 for a robot that does not skid)
  double v_sigma_mps = 0.0;    ///< 1-sigma of v (height bumps + sub-pixel noise)
  double omega_sigma_radps = 0.0;
  double dt_s = 0.0;
  double min_texture_gray = 0.0;  ///< the weaker patch's gray-level std
  double min_peak = 0.0;          ///< the weaker patch's normalised correlation peak (0..1)
  double max_shift_px = 0.0;      ///< the larger patch shift
  double rigidity_error_px = 0.0;
  bool after_drop = false;  ///< the interval was longer than drop_factor x the previous one
  bool ok() const noexcept { return verdict == GroundVoVerdict::kOk; }
};

class GroundVisualOdometry {
 public:
  static constexpr int kN = limits::kGroundPatchSide;
  using Complex = std::complex<float>;

  /// Validates the configuration (finite, positive; two patches fit the frame and the limits).
  [[nodiscard]] Status configure(const GroundVoConfig& config) noexcept;
  /// Feeds one frame (its size must be the configured one). An accepted frame becomes the
  /// reference for the next one; a frame rejected for its content (textureless, weak peak, too
  /// fast, inconsistent) does not: the next one is compared with the last good frame until that
  /// is older than max_dt_s (then kGap and a restart from the frame after).
  [[nodiscard]] GroundVoEstimate update(GrayView image, std::int64_t stamp_ns) noexcept;
  /// Forgets the previous frame (the next update() is a kFirstFrame).
  void reset() noexcept {
    has_previous_ = false;
    last_rate_px_s_ = -1.0;
  }

  const GroundVoConfig& config() const noexcept { return config_; }
  std::uint64_t acceptedCount() const noexcept { return counts_[0]; }
  /// Frames that gave the verdict (kFirstFrame .. kInconsistent).
  std::uint64_t count(GroundVoVerdict verdict) const noexcept {
    return counts_[static_cast<std::size_t>(verdict)];
  }
  std::uint64_t droppedFrameCount() const noexcept { return dropped_; }

 private:
  using Grid = std::array<Complex, static_cast<std::size_t>(kN) * kN>;
  /// Windowed, mean-removed patches of `image` (moved by the integer offsets) packed as
  /// re + i im, transformed; the patches' gray-level std in *texture (min of both).
  void transformPatches(GrayView image, const int (&offset_u)[2], const int (&offset_v)[2],
                        Grid* spectrum, double* texture) const noexcept;
  /// The same patches of the current frame resampled (bilinear) at the previous patches'
  /// centres moved by (du, dv) and rotated by alpha (image rotation, radians).
  void warpPatches(GrayView image, const double (&du)[2], const double (&dv)[2], double alpha,
                   Grid* spectrum) const noexcept;
  /// Both patches' normalised cross-power spectra into cross_ for |f| <= band (and packed into
  /// work_ for the inverse FFT when `pack`).
  void crossPower(const Grid& previous, const Grid& current, int band, bool pack) noexcept;
  void fft2d(Grid* grid, bool inverse) const noexcept;
  /// In-place radix-2 FFT of every column (unscaled; `inverse`: conjugate twiddles).
  void fftColumns(Grid* grid, bool inverse) const noexcept;
  /// The integer peak of a real correlation surface (re or im part of `grid`) and its height.
  void peak(const Grid& grid, bool imag, double* du, double* dv, double* strength) const noexcept;
  /// The sub-pixel shift from the phase slope of a normalised cross-power spectrum.
  void phaseSlope(const Grid& cross, double* du, double* dv) const noexcept;
  GroundVoEstimate finish(GroundVoEstimate e, std::int64_t stamp_ns) noexcept;

  GroundVoConfig config_{};
  bool configured_ = false;
  std::array<int, 2> patch_u0_{};  ///< left columns of the two patches
  int patch_v0_ = 0;               ///< top row of both
  std::array<float, kN> window_{};  ///< 1-D Hann window (separable)
  std::array<Complex, kN / 2> twiddle_{};
  std::array<std::uint8_t, kN> bit_reverse_{};
  Grid previous_{};  ///< spectrum of the previous frame's packed patches
  Grid current_{};
  /// Motion-compensated refinements of the sub-pixel shifts per frame (update()).
  static constexpr int kRefinements = 1;
  Grid work_{};
  mutable float patch_[static_cast<std::size_t>(kN) * kN] = {};  ///< one resampled patch
  std::array<Grid, 2> cross_{};  ///< the two patches' normalised cross-power spectra
  bool has_previous_ = false;
  std::int64_t previous_stamp_ns_ = 0;
  double last_dt_s_ = 0.0;
  double last_rate_px_s_ = -1.0;  ///< the last accepted frame's largest shift / dt; < 0: none
  std::array<std::uint64_t, 8> counts_{};
  std::uint64_t dropped_ = 0;
};

}  // namespace signloc::odometry
