// Odometry sources of the paper's prediction step (§4.1) and their fusion.
//
// - WheelOdometry: a differential drive's cumulative encoder tick counts -> (v, omega) of the
//   robot frame {R} (x forward, y left), from the wheel radii, ticks per revolution and track.
// - Visual odometry arrives already as (v, omega) (VelocitySample), with its own noise.
// - SlipDetector: compares the two; "slipping" starts when the disagreement exceeds the enter
//   thresholds for enter_samples consecutive comparisons and ends when it stays below the (lower)
//   exit thresholds for exit_samples comparisons (hysteresis, so the source does not chatter).
//   With window_s > 0 the residuals are also integrated (a leaky integral, time constant
//   window_s): between consecutive visual samples, the wheels' distance and heading (their
//   integral interpolated at the visual stamps, so that neither source lags the other) minus
//   the visual ones. A slip too slow for the per-sample thresholds, whose floor is the ticks'
//   quantisation noise, still shows there: the quantisation of cumulative counts does not add up.
//   The per-sample comparison pits the latest wheel interval against an older, longer visual
//   one; with max_accel_mps2 / max_turn_accel_radps2 > 0 (and a window) the part of the wheels'
//   change since the visual interval that the robot's acceleration limit can explain over the
//   lag between the two intervals' centres is not counted as disagreement (accelerations and
//   turn starts and ends are no slip; a slip's step change is, beyond that bound).
// - OdometrySelector: the paper's policy: wheel odometry most of the time, visual odometry while
//   slipping; reports which source it chose so the filter uses that source's noise.
//
// Units: metres, radians, seconds; timestamps in nanoseconds of one monotonic clock.
#pragma once

#include <cstdint>

#include "signloc/status.hpp"

namespace signloc {

enum class OdometrySource : std::uint8_t { kWheel = 0, kVisual = 1 };
const char* toString(OdometrySource source) noexcept;

/// Robot-frame velocities: v_mps along x_R, omega_radps about z_R (counter-clockwise positive).
struct VelocitySample {
  double v_mps = 0.0;
  double omega_radps = 0.0;
  std::int64_t stamp_ns = 0;  ///< time the velocities refer to (end of the measured interval)
};

struct DiffDriveParams {
  double ticks_per_rev = 4096.0;     ///< encoder ticks per wheel revolution (after gearing)
  double left_wheel_radius_m = 0.1;  ///< effective rolling radius of the left wheel
  double right_wheel_radius_m = 0.1;
  double track_width_m = 0.4;  ///< distance between the wheel contact points
  /// Longest accepted interval between two tick readings; longer gaps are rejected (counted) and
  /// restart the differencing.
  double max_dt_s = 1.0;
  /// Width of the tick counters fed to update(), bits (2..64): counts are differenced modulo
  /// 2^counter_bits and the difference taken the short way round (sign-extended), so a counter
  /// that wraps (a 32-bit hardware register passed in as uint32 or int32, or a 64-bit total past
  /// INT64_MAX) gives the true small step. Steps of 2^(counter_bits-1) ticks or more between two
  /// readings are indistinguishable from wraps.
  int counter_bits = 64;
};

/// Signed difference now - previous of two readings of a `bits`-wide wrapping counter (2..64):
/// (now - previous) mod 2^bits, mapped to [-2^(bits-1), 2^(bits-1)). Never overflows.
std::int64_t wrappedTickDelta(std::int64_t now, std::int64_t previous, int bits) noexcept;

/// Cumulative tick counters -> velocities. Counters are totals since start of counter_bits
/// width, differenced with wrap handling (wrappedTickDelta).
class WheelOdometry {
 public:
  /// Validates the parameters (all positive and finite).
  [[nodiscard]] Status configure(const DiffDriveParams& params) noexcept;

  /// Feeds one reading. Returns the velocities over the interval since the previous reading;
  /// kNotFound for the first reading (nothing to difference), kOutOfRange (counted in
  /// rejectedDtCount()) when the time did not advance or the gap exceeds max_dt_s.
  Expected<VelocitySample> update(std::int64_t left_ticks, std::int64_t right_ticks,
                                  std::int64_t stamp_ns) noexcept;
  void reset() noexcept { has_previous_ = false; }
  std::uint64_t rejectedDtCount() const noexcept { return rejected_dt_; }
  /// Length of the interval of the last sample update() returned, seconds (0 before any): the
  /// dt to integrate that sample over (ParticleFilter::predictDt), also for the first interval
  /// and the first one after a gap, which a filter clock started by the samples would lose.
  double lastIntervalS() const noexcept { return last_interval_s_; }
  const DiffDriveParams& params() const noexcept { return params_; }

 private:
  DiffDriveParams params_{};
  bool configured_ = false;
  bool has_previous_ = false;
  std::int64_t prev_left_ = 0;
  std::int64_t prev_right_ = 0;
  std::int64_t prev_stamp_ns_ = 0;
  std::uint64_t rejected_dt_ = 0;
  double last_interval_s_ = 0.0;
};

struct SlipConfig {
  double enter_v_mps = 0.15;        ///< |v_wheel - v_visual| above this counts toward slipping
  double enter_omega_radps = 0.30;  ///< |omega_wheel - omega_visual| above this, too
  double exit_v_mps = 0.05;         ///< both residuals below the exit values count toward grip
  double exit_omega_radps = 0.10;
  int enter_samples = 2;  ///< consecutive disagreeing comparisons to declare slipping
  int exit_samples = 5;   ///< consecutive agreeing comparisons to declare grip again
  /// Time constant of the integrated residuals, seconds (0 = off): they measure the distance
  /// and heading by which the sources disagree over about the last window_s.
  double window_s = 0.0;
  /// |integrated v residual| above this counts toward slipping; grip needs it below half.
  double enter_distance_m = 0.0;
  /// |integrated omega residual| above this counts toward slipping; grip needs it below half.
  double enter_heading_rad = 0.0;
  /// The robot's largest genuine |dv/dt|, m/s^2 (0 = off; needs window_s > 0): up to this
  /// times the lag between the wheel and the visual intervals' centres, the wheels' speed change
  /// since the visual interval is not disagreement.
  double max_accel_mps2 = 0.0;
  /// Likewise the largest genuine |d omega/dt|, rad/s^2 (0 = off; needs window_s > 0).
  double max_turn_accel_radps2 = 0.0;
};

class SlipDetector {
 public:
  /// Exit thresholds must not exceed the enter ones; counts >= 1; all finite; with a window,
  /// its thresholds > 0.
  [[nodiscard]] Status configure(const SlipConfig& config) noexcept;
  /// One comparison; returns whether the robot is (now) considered slipping. Non-finite inputs
  /// are ignored (counted in rejectedCount()) and leave the state as it was.
  bool update(const VelocitySample& wheel, const VelocitySample& visual) noexcept;
  bool slipping() const noexcept { return slipping_; }
  std::uint64_t rejectedCount() const noexcept { return rejected_; }
  std::uint64_t transitions() const noexcept { return transitions_; }
  /// The per-sample residuals of the last comparison (wheel - visual, less the acceleration
  /// allowance), m/s and rad/s.
  double sampleResidualMps() const noexcept { return sample_v_mps_; }
  double sampleResidualRadps() const noexcept { return sample_omega_radps_; }
  /// The integrated residuals (wheel - visual; 0 without a window), metres and radians.
  double integratedDistanceM() const noexcept { return residual_m_; }
  double integratedHeadingRad() const noexcept { return residual_rad_; }
  void reset() noexcept;

 private:
  /// The wheels' integral at a time: distance and heading since the detector started.
  struct WheelIntegral {
    std::int64_t stamp_ns = 0;
    double distance_m = 0.0;
    double heading_rad = 0.0;
  };
  /// Advances the wheels' integral to `wheel` and, when a new visual sample lies inside the
  /// wheel interval, the residuals over the interval since the previous visual sample
  /// (restarting after gaps longer than the window).
  void integrate(const VelocitySample& wheel, const VelocitySample& visual) noexcept;

  SlipConfig config_{};
  bool slipping_ = false;
  double residual_m_ = 0.0;
  double residual_rad_ = 0.0;
  WheelIntegral wheel_{};    ///< at the last wheel sample
  WheelIntegral before_{};   ///< at the one before (the interval a visual stamp falls into)
  WheelIntegral at_visual_{};  ///< interpolated at the last visual sample used
  /// The wheels' mean velocities over the last visual sample's interval and that interval, s
  /// (0: unknown).
  double wheel_v_over_visual_mps_ = 0.0;
  double wheel_omega_over_visual_radps_ = 0.0;
  double visual_interval_s_ = 0.0;
  double wheel_interval_s_ = 0.0;  ///< of the last wheel sample
  double sample_v_mps_ = 0.0;
  double sample_omega_radps_ = 0.0;
  bool has_wheel_ = false;
  bool has_visual_ = false;
  int run_ = 0;  ///< consecutive comparisons pointing to the other state
  std::uint64_t rejected_ = 0;
  std::uint64_t transitions_ = 0;
};

/// What the prediction step should integrate.
struct OdometryChoice {
  VelocitySample velocity{};
  OdometrySource source = OdometrySource::kWheel;
  bool slipping = false;
};

/// The paper's policy: wheel odometry unless slipping is detected, then visual odometry.
/// Visual samples older than max_visual_age_ns relative to the wheel sample are not compared
/// (and not used): the wheel is then the only source.
class OdometrySelector {
 public:
  [[nodiscard]] Status configure(const SlipConfig& slip, std::int64_t max_visual_age_ns) noexcept;
  /// Latest visual odometry measurement (may arrive at its own rate).
  void onVisual(const VelocitySample& visual) noexcept;
  /// Decides with a new wheel sample.
  OdometryChoice select(const VelocitySample& wheel) noexcept;
  const SlipDetector& detector() const noexcept { return slip_; }
  std::uint64_t visualUsedCount() const noexcept { return visual_used_; }
  std::uint64_t wheelUsedCount() const noexcept { return wheel_used_; }

 private:
  SlipDetector slip_{};
  std::int64_t max_visual_age_ns_ = 200000000;
  VelocitySample visual_{};
  bool has_visual_ = false;
  std::uint64_t visual_used_ = 0;
  std::uint64_t wheel_used_ = 0;
};

}  // namespace signloc
