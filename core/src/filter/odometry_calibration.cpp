#include "signloc/filter/odometry_calibration.hpp"

#include <cmath>

#include "signloc/math/finite.hpp"

namespace signloc {

Status OdometryCalibrator::configure(const OdometryCalibrationConfig& c) noexcept {
  if (!positiveFinite(c.prior_weight))
    return {StatusCode::kInvalidArgument, "odometry calibration: prior_weight must be > 0"};
  if (!nonNegativeFinite(c.min_v_mps) || !nonNegativeFinite(c.min_omega_radps) ||
      !nonNegativeFinite(c.max_interval_mismatch_s))
    return {StatusCode::kInvalidArgument,
            "odometry calibration: thresholds must be finite and >= 0"};
  if (!positiveFinite(c.max_residual_v_mps) || !positiveFinite(c.max_residual_omega_radps))
    return {StatusCode::kInvalidArgument, "odometry calibration: residual gates must be > 0"};
  *this = OdometryCalibrator{};
  config_ = c;
  n00_ = n11_ = c.prior_weight;
  rv0_ = c.prior_weight;  // prior b = (1, 0)
  rw1_ = c.prior_weight;  // prior a = (0, 1)
  return Status::ok();
}

void OdometryCalibrator::onWheel(const VelocitySample& w) noexcept {
  if (!std::isfinite(w.v_mps) || !std::isfinite(w.omega_radps)) return;
  if (have_wheel_stamp_ && w.stamp_ns > wheel_stamp_ns_) {
    const double dt = static_cast<double>(w.stamp_ns - wheel_stamp_ns_) * 1e-9;
    acc_dist_m_ += w.v_mps * dt;
    acc_turn_rad_ += w.omega_radps * dt;
    acc_dt_s_ += dt;
  }
  have_wheel_stamp_ = true;
  wheel_stamp_ns_ = w.stamp_ns;
}

void OdometryCalibrator::onVisual(const VelocitySample& vis, bool slipping) noexcept {
  const double span_s = static_cast<double>(vis.stamp_ns - visual_stamp_ns_) * 1e-9;
  const bool paired = have_visual_stamp_ && span_s > 0.0 && acc_dt_s_ > 0.0 &&
                      std::fabs(acc_dt_s_ - span_s) <= config_.max_interval_mismatch_s;
  const double vw = paired ? acc_dist_m_ / acc_dt_s_ : 0.0;
  const double ww = paired ? acc_turn_rad_ / acc_dt_s_ : 0.0;
  have_visual_stamp_ = true;
  visual_stamp_ns_ = vis.stamp_ns;
  acc_dist_m_ = acc_turn_rad_ = acc_dt_s_ = 0.0;
  if (!paired || slipping || !std::isfinite(vis.v_mps) || !std::isfinite(vis.omega_radps)) return;
  if (std::fabs(vw) < config_.min_v_mps && std::fabs(ww) < config_.min_omega_radps) return;
  const double rv = vis.v_mps - (cal_.b0 * vw + cal_.b1 * ww);
  const double rw = vis.omega_radps - (cal_.a0 * vw + cal_.a1 * ww);
  if (std::fabs(rv) > config_.max_residual_v_mps ||
      std::fabs(rw) > config_.max_residual_omega_radps) {
    ++rejected_;
    return;
  }
  n00_ += vw * vw;
  n01_ += vw * ww;
  n11_ += ww * ww;
  rv0_ += vw * vis.v_mps;
  rv1_ += ww * vis.v_mps;
  rw0_ += vw * vis.omega_radps;
  rw1_ += ww * vis.omega_radps;
  ++used_;
  solve();
}

void OdometryCalibrator::solve() noexcept {
  const double det = n00_ * n11_ - n01_ * n01_;
  if (!(det > 0.0) || !std::isfinite(det)) return;  // the prior keeps det > 0; guard anyway
  cal_.b0 = (n11_ * rv0_ - n01_ * rv1_) / det;
  cal_.b1 = (n00_ * rv1_ - n01_ * rv0_) / det;
  cal_.a0 = (n11_ * rw0_ - n01_ * rw1_) / det;
  cal_.a1 = (n00_ * rw1_ - n01_ * rw0_) / det;
}

VelocitySample OdometryCalibrator::apply(const VelocitySample& w) const noexcept {
  VelocitySample out = w;
  out.v_mps = cal_.b0 * w.v_mps + cal_.b1 * w.omega_radps;
  out.omega_radps = cal_.a0 * w.v_mps + cal_.a1 * w.omega_radps;
  return out;
}

}  // namespace signloc
