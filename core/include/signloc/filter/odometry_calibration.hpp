// Online calibration of the wheel odometry against the visual odometry.
//
// Why: a differential drive's nominal wheel radii and track are never exact. A left/right radius
// mismatch of 0.8 % (paper-5: 0.1080 / 0.1071 m driven as 0.1075 m) makes the wheel odometry
// turn by ~0.016 rad per metre driven, a 2 % track error over-turns every turn in place by 2 %;
// both are SYSTEMATIC, so between two sign detections (often 30 s apart) the prediction drifts
// away by metres in a way no amount of per-step noise models. The visual odometry is immune to
// slip and has no such bias (its errors are zero-mean: vertical-motion bumps and white noise), so
// the linear map from the wheel's (v, omega) to the visual (v, omega) is the calibration:
//
//   v_true     = b0 * v_wheel + b1 * omega_wheel
//   omega_true = a0 * v_wheel + a1 * omega_wheel
//
// (exact for wrong radii and track: the true wheel speeds are fixed multiples of the measured
// ones). The coefficients are the least-squares fit over every pair (visual sample, wheel motion
// over the same interval) that is not slipping, regularised toward the identity (the nominal
// calibration) with `prior_weight` pseudo-samples, so the first seconds stay nominal.
// Outliers (slip the selector has not flagged yet, a bump) are gated on the residual.
//
// Units: m/s, rad/s, seconds; stamps in ns of one clock. No allocation.
#pragma once

#include <cstdint>

#include "signloc/filter/odometry.hpp"
#include "signloc/status.hpp"

namespace signloc {

struct OdometryCalibrationConfig {
  /// Weight of the nominal calibration, in samples of 1 (m/s)^2 or (rad/s)^2 excitation.
  double prior_weight = 2.0;
  /// Pairs whose wheel |v| and |omega| are both below these carry no information: skipped.
  double min_v_mps = 0.05;
  double min_omega_radps = 0.05;
  /// A pair whose residual after the current calibration exceeds either is an outlier.
  double max_residual_v_mps = 0.10;
  double max_residual_omega_radps = 0.10;
  /// The wheel motion accumulated since the previous visual sample must span that sample's
  /// interval within this tolerance (else the pair is skipped: a gap or a clock mismatch).
  double max_interval_mismatch_s = 0.011;
};

struct OdometryCalibration {
  double b0 = 1.0, b1 = 0.0;  ///< v = b0 v_w + b1 omega_w
  double a0 = 0.0, a1 = 1.0;  ///< omega = a0 v_w + a1 omega_w
};

class OdometryCalibrator {
 public:
  [[nodiscard]] Status configure(const OdometryCalibrationConfig& config) noexcept;

  /// A raw wheel velocity over the interval ending at wheel.stamp_ns (the interval starts at
  /// the previous call's stamp; the first call only starts the clock). Non-finite: ignored.
  void onWheel(const VelocitySample& wheel) noexcept;
  /// A visual odometry sample: the mean velocity over the interval since the previous visual
  /// sample. Paired with the wheel motion accumulated since then unless `slipping`.
  void onVisual(const VelocitySample& visual, bool slipping) noexcept;
  /// The wheel velocity through the current calibration (stamp unchanged).
  VelocitySample apply(const VelocitySample& wheel) const noexcept;

  const OdometryCalibration& calibration() const noexcept { return cal_; }
  std::uint64_t pairsUsed() const noexcept { return used_; }
  std::uint64_t pairsRejected() const noexcept { return rejected_; }

 private:
  void solve() noexcept;

  OdometryCalibrationConfig config_{};
  OdometryCalibration cal_{};
  // Normal equations of the two fits (shared 2x2 matrix: same regressors).
  double n00_ = 0.0, n01_ = 0.0, n11_ = 0.0;
  double rv0_ = 0.0, rv1_ = 0.0, rw0_ = 0.0, rw1_ = 0.0;
  // Wheel motion accumulated since the last visual sample.
  double acc_dist_m_ = 0.0, acc_turn_rad_ = 0.0, acc_dt_s_ = 0.0;
  bool have_wheel_stamp_ = false;
  std::int64_t wheel_stamp_ns_ = 0;
  bool have_visual_stamp_ = false;
  std::int64_t visual_stamp_ns_ = 0;
  std::uint64_t used_ = 0;
  std::uint64_t rejected_ = 0;
};

}  // namespace signloc
