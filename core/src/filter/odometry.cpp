#include "signloc/filter/odometry.hpp"

#include <cmath>
#include <cstring>

#include "signloc/math/deterministic_math.hpp"
#include "signloc/math/finite.hpp"

namespace signloc {

const char* toString(OdometrySource source) noexcept {
  switch (source) {
    case OdometrySource::kWheel:
      return "wheel";
    case OdometrySource::kVisual:
      return "visual";
  }
  return "unknown";
}

std::int64_t wrappedTickDelta(std::int64_t now, std::int64_t previous, int bits) noexcept {
  // Unsigned arithmetic wraps by definition; keep the low `bits` bits and sign-extend them.
  std::uint64_t d = static_cast<std::uint64_t>(now) - static_cast<std::uint64_t>(previous);
  if (bits < 64) {
    const std::uint64_t mask = (std::uint64_t{1} << bits) - 1;
    const std::uint64_t sign = std::uint64_t{1} << (bits - 1);
    d &= mask;
    if (d & sign) d |= ~mask;
  }
  // Two's complement reinterpretation (defined for every value in C++20, and by GCC and Clang).
  std::int64_t out;
  std::memcpy(&out, &d, sizeof out);
  return out;
}

Status WheelOdometry::configure(const DiffDriveParams& params) noexcept {
  if (!positiveFinite(params.ticks_per_rev))
    return {StatusCode::kInvalidArgument, "wheel odometry: ticks_per_rev must be > 0 and finite"};
  if (!positiveFinite(params.left_wheel_radius_m) || !positiveFinite(params.right_wheel_radius_m))
    return {StatusCode::kInvalidArgument, "wheel odometry: wheel radii must be > 0 and finite"};
  if (!positiveFinite(params.track_width_m))
    return {StatusCode::kInvalidArgument, "wheel odometry: track_width_m must be > 0 and finite"};
  if (!positiveFinite(params.max_dt_s))
    return {StatusCode::kInvalidArgument, "wheel odometry: max_dt_s must be > 0 and finite"};
  if (params.counter_bits < 2 || params.counter_bits > 64)
    return {StatusCode::kInvalidArgument, "wheel odometry: counter_bits must be in 2..64"};
  params_ = params;
  configured_ = true;
  has_previous_ = false;
  return Status::ok();
}

Expected<VelocitySample> WheelOdometry::update(std::int64_t left_ticks, std::int64_t right_ticks,
                                               std::int64_t stamp_ns) noexcept {
  if (!configured_) return Status(StatusCode::kInvalidArgument, "wheel odometry: not configured");
  if (!has_previous_) {
    has_previous_ = true;
    prev_left_ = left_ticks;
    prev_right_ = right_ticks;
    prev_stamp_ns_ = stamp_ns;
    return Status(StatusCode::kNotFound, "wheel odometry: first reading, no interval yet");
  }
  // Stamps are monotonic nanoseconds: a difference beyond int64 is a corrupt reading, and the
  // wrapping difference keeps it defined (it comes out negative or huge and is rejected below).
  const std::int64_t dt_ns = wrappedTickDelta(stamp_ns, prev_stamp_ns_, 64);
  const double dt_s = static_cast<double>(dt_ns) * 1e-9;
  if (dt_ns <= 0) {
    ++rejected_dt_;  // time went backwards or stood still: keep the previous reading
    return Status(StatusCode::kOutOfRange, "wheel odometry: timestamp did not advance");
  }
  const std::int64_t dl = wrappedTickDelta(left_ticks, prev_left_, params_.counter_bits);
  const std::int64_t dr = wrappedTickDelta(right_ticks, prev_right_, params_.counter_bits);
  prev_left_ = left_ticks;
  prev_right_ = right_ticks;
  prev_stamp_ns_ = stamp_ns;
  if (dt_s > params_.max_dt_s) {
    ++rejected_dt_;  // a gap: restart differencing from this reading
    return Status(StatusCode::kOutOfRange, "wheel odometry: gap between readings exceeds max_dt_s");
  }
  const double rad_per_tick = det::kTwoPi / params_.ticks_per_rev;
  const double dist_l = static_cast<double>(dl) * rad_per_tick * params_.left_wheel_radius_m;
  const double dist_r = static_cast<double>(dr) * rad_per_tick * params_.right_wheel_radius_m;
  VelocitySample out;
  out.v_mps = 0.5 * (dist_l + dist_r) / dt_s;
  out.omega_radps = (dist_r - dist_l) / (params_.track_width_m * dt_s);
  out.stamp_ns = stamp_ns;
  last_interval_s_ = dt_s;
  return out;
}

Status SlipDetector::configure(const SlipConfig& config) noexcept {
  if (!nonNegativeFinite(config.enter_v_mps) || !nonNegativeFinite(config.enter_omega_radps) ||
      !nonNegativeFinite(config.exit_v_mps) || !nonNegativeFinite(config.exit_omega_radps))
    return {StatusCode::kInvalidArgument, "slip detector: thresholds must be >= 0 and finite"};
  if (config.exit_v_mps > config.enter_v_mps || config.exit_omega_radps > config.enter_omega_radps)
    return {StatusCode::kInvalidArgument,
            "slip detector: exit thresholds must not exceed enter thresholds (hysteresis)"};
  if (config.enter_samples < 1 || config.exit_samples < 1)
    return {StatusCode::kInvalidArgument, "slip detector: sample counts must be >= 1"};
  if (!nonNegativeFinite(config.window_s) || !nonNegativeFinite(config.enter_distance_m) ||
      !nonNegativeFinite(config.enter_heading_rad))
    return {StatusCode::kInvalidArgument,
            "slip detector: window_s and its thresholds must be >= 0 and finite"};
  if (!nonNegativeFinite(config.max_accel_mps2) || !nonNegativeFinite(config.max_turn_accel_radps2))
    return {StatusCode::kInvalidArgument,
            "slip detector: max_accel_mps2 and max_turn_accel_radps2 must be >= 0 and finite"};
  if (config.window_s <= 0.0 && (config.max_accel_mps2 > 0.0 || config.max_turn_accel_radps2 > 0.0))
    return {StatusCode::kInvalidArgument,
            "slip detector: max_accel_mps2 / max_turn_accel_radps2 need window_s > 0"};
  if (config.window_s > 0.0 && (config.enter_distance_m <= 0.0 || config.enter_heading_rad <= 0.0))
    return {StatusCode::kInvalidArgument,
            "slip detector: with window_s > 0, enter_distance_m and enter_heading_rad must be > 0"};
  config_ = config;
  reset();
  return Status::ok();
}

void SlipDetector::reset() noexcept {
  slipping_ = false;
  run_ = 0;
  residual_m_ = 0.0;
  residual_rad_ = 0.0;
  has_wheel_ = false;
  has_visual_ = false;
  visual_interval_s_ = 0.0;
  wheel_interval_s_ = 0.0;
  sample_v_mps_ = 0.0;
  sample_omega_radps_ = 0.0;
}

void SlipDetector::integrate(const VelocitySample& wheel, const VelocitySample& visual) noexcept {
  if (config_.window_s <= 0.0) return;
  const double dt_s = static_cast<double>(wheel.stamp_ns - wheel_.stamp_ns) * 1e-9;
  if (has_wheel_ && dt_s > 0.0 && dt_s <= config_.window_s) {
    wheel_interval_s_ = dt_s;
    before_ = wheel_;
    wheel_.distance_m += wheel.v_mps * dt_s;
    wheel_.heading_rad += wheel.omega_radps * dt_s;
  } else {  // the first wheel sample, or after a gap: everything restarts
    has_visual_ = false;
    residual_m_ = 0.0;
    residual_rad_ = 0.0;
    visual_interval_s_ = 0.0;
    wheel_interval_s_ = 0.0;
    before_ = wheel_;
    before_.stamp_ns = wheel.stamp_ns;
  }
  wheel_.stamp_ns = wheel.stamp_ns;
  has_wheel_ = true;
  const std::int64_t tv = visual.stamp_ns;
  if ((has_visual_ && tv == at_visual_.stamp_ns) || tv < before_.stamp_ns || tv > wheel_.stamp_ns)
    return;  // not a new visual sample, or not inside this wheel interval
  const std::int64_t span = wheel_.stamp_ns - before_.stamp_ns;
  const double f = span > 0 ? static_cast<double>(tv - before_.stamp_ns) / static_cast<double>(span)
                            : 1.0;
  const WheelIntegral now{tv, before_.distance_m + f * (wheel_.distance_m - before_.distance_m),
                          before_.heading_rad + f * (wheel_.heading_rad - before_.heading_rad)};
  const double dv_s = static_cast<double>(tv - at_visual_.stamp_ns) * 1e-9;
  if (has_visual_ && dv_s > 0.0 && dv_s <= config_.window_s) {
    const double keep = std::exp(-dv_s / config_.window_s);
    residual_m_ = residual_m_ * keep + (now.distance_m - at_visual_.distance_m) - visual.v_mps * dv_s;
    residual_rad_ =
        residual_rad_ * keep + (now.heading_rad - at_visual_.heading_rad) - visual.omega_radps * dv_s;
    wheel_v_over_visual_mps_ = (now.distance_m - at_visual_.distance_m) / dv_s;
    wheel_omega_over_visual_radps_ = (now.heading_rad - at_visual_.heading_rad) / dv_s;
    visual_interval_s_ = dv_s;
  } else {
    residual_m_ = 0.0;
    residual_rad_ = 0.0;
    visual_interval_s_ = 0.0;
  }
  at_visual_ = now;
  has_visual_ = true;
}

bool SlipDetector::update(const VelocitySample& wheel, const VelocitySample& visual) noexcept {
  if (!std::isfinite(wheel.v_mps) || !std::isfinite(wheel.omega_radps) ||
      !std::isfinite(visual.v_mps) || !std::isfinite(visual.omega_radps)) {
    ++rejected_;
    return slipping_;
  }
  integrate(wheel, visual);
  double dv_signed = wheel.v_mps - visual.v_mps;
  double dw_signed = wheel.omega_radps - visual.omega_radps;
  if (visual_interval_s_ > 0.0 &&
      (config_.max_accel_mps2 > 0.0 || config_.max_turn_accel_radps2 > 0.0)) {
    // wheel - visual = (wheel over the visual interval - visual) + (wheel now - wheel over the
    // visual interval); of the second term, what the acceleration limit allows over the lag
    // between the intervals' centres is motion the visual sample could not see yet.
    const double lag_s = std::fabs(
        static_cast<double>(wheel.stamp_ns - visual.stamp_ns) * 1e-9 -
        0.5 * (wheel_interval_s_ - visual_interval_s_));
    const auto explained = [lag_s](double change, double limit) {
      const double bound = limit * lag_s;
      return std::fmax(-bound, std::fmin(bound, change));
    };
    dv_signed -= explained(wheel.v_mps - wheel_v_over_visual_mps_, config_.max_accel_mps2);
    dw_signed -= explained(wheel.omega_radps - wheel_omega_over_visual_radps_,
                           config_.max_turn_accel_radps2);
  }
  sample_v_mps_ = dv_signed;
  sample_omega_radps_ = dw_signed;
  const double dv = std::fabs(dv_signed);
  const double dw = std::fabs(dw_signed);
  const bool windowed = config_.window_s > 0.0;
  const double rd = std::fabs(residual_m_), rw = std::fabs(residual_rad_);
  if (!slipping_) {
    const bool disagree = dv > config_.enter_v_mps || dw > config_.enter_omega_radps ||
                          (windowed && (rd > config_.enter_distance_m ||
                                        rw > config_.enter_heading_rad));
    run_ = disagree ? run_ + 1 : 0;
    if (run_ >= config_.enter_samples) {
      slipping_ = true;
      run_ = 0;
      ++transitions_;
    }
  } else {
    const bool agree = dv < config_.exit_v_mps && dw < config_.exit_omega_radps &&
                       (!windowed || (rd < 0.5 * config_.enter_distance_m &&
                                      rw < 0.5 * config_.enter_heading_rad));
    run_ = agree ? run_ + 1 : 0;
    if (run_ >= config_.exit_samples) {
      slipping_ = false;
      run_ = 0;
      ++transitions_;
    }
  }
  return slipping_;
}

Status OdometrySelector::configure(const SlipConfig& slip,
                                   std::int64_t max_visual_age_ns) noexcept {
  if (max_visual_age_ns <= 0)
    return {StatusCode::kInvalidArgument, "odometry selector: max_visual_age_ns must be > 0"};
  SIGNLOC_RETURN_IF_ERROR(slip_.configure(slip));
  max_visual_age_ns_ = max_visual_age_ns;
  has_visual_ = false;
  return Status::ok();
}

void OdometrySelector::onVisual(const VelocitySample& visual) noexcept {
  visual_ = visual;
  has_visual_ = true;
}

OdometryChoice OdometrySelector::select(const VelocitySample& wheel) noexcept {
  OdometryChoice choice;
  choice.velocity = wheel;
  const std::int64_t age = wheel.stamp_ns - visual_.stamp_ns;
  const bool visual_fresh = has_visual_ && age <= max_visual_age_ns_ && age >= -max_visual_age_ns_;
  if (visual_fresh) {
    choice.slipping = slip_.update(wheel, visual_);
    if (choice.slipping && std::isfinite(visual_.v_mps) && std::isfinite(visual_.omega_radps)) {
      choice.velocity = visual_;
      choice.velocity.stamp_ns = wheel.stamp_ns;
      choice.source = OdometrySource::kVisual;
    }
  } else {
    choice.slipping = slip_.slipping();
  }
  if (choice.source == OdometrySource::kVisual) {
    ++visual_used_;
  } else {
    ++wheel_used_;
  }
  return choice;
}

}  // namespace signloc
